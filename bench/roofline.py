#!/usr/bin/env python3
"""The roofline of docs/core.md from the benchmarks' JSON (issue 17, section 3).

    taskset -c 1 build/bin/mpog-bench --benchmark_filter='Kernel|BackwardPass' \
        --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
        --benchmark_out=roofline.json --benchmark_out_format=json
    build/bin/mpog-cars-bench --benchmark_filter=GamePass \
        --benchmark_out=cars.json --benchmark_out_format=json
    python3 bench/roofline.py roofline.json cars.json

Prints the kernels' median GFLOP/s and their fraction of BM_Kernel_PeakFma, then for each game
pass figure its counted GFLOP/s (the GFLOPs counter, bench/flops.h) against two bounds: the
kernel of its largest product class (Z A by blocks, NX x 8 by 8 x 8), and the pass's
kernel-limited rate, the rate at which its flop mix would run if every product ran at its
kernel's measured rate: sum(f_k) / sum(f_k / r_k) over the product classes k below. The class
breakdown repeats bench/flops.h's structured count by class, and is checked against the
benchmark's `flops` counter.
"""
import json
import sys


def P(m, k, n):
    return 2 * m * k * n


def elimination(K, C):
    f = 0
    for k in range(K):
        b = K - 1 - k
        f += b * (1 + 2 * b + 2 * C) + b * 2 * C + C
    return f


def game_pass_classes(N, n=8, m=2):
    """Per step flops of the structured game pass by product class -> (flops, kernel name)."""
    NX, NU, U = N * n, N * m, N * (N + 1) // 2
    prod = lambda a, b, c, acc=False: f"BM_Kernel_Product<{a}, {b}, {c}, {'true' if acc else 'false'}>"
    c = {
        "Z A by blocks": (N * N * P(NX, n, n), prod(NX, n, n)),
        "A^II'(ZF)_IJ": (N * U * P(n, n, n), prod(n, n, n)),
        "(Z B) P, rank NU": (N * P(NX, NU, NX), prod(NX, NU, NX, True)),
        "P_I'(BZF)_J, rank NU": (N * U * P(n, NU, n), prod(n, NU, n, True)),
        "B'Z, B'(Z F)": (N * (P(m, n, NX) + N * P(m, n, NX)), prod(m, n, NX)),
        "Z B by blocks": (N * N * P(NX, n, m), prod(NX, n, m)),
        "thin (2 rows)": (N * (N * P(m, n, m) + N * P(m, n, n) +
                               (N - 1) * (P(m, n, n) + P(m, n, m) + P(m, m, m))), prod(m, n, n)),
        "matrix-vector, dots": (P(NX, NU, 1) + N * (P(m, n, 1) + P(NX, NX, 1) + P(NU, NU, 1) +
                                                    N * P(n, n, 1) + N * P(m, n, 1) + P(NX, NU, 1) +
                                                    P(NU, NU, 1) + 4 * NU + P(NX, NX, 1) + 4 * NX),
                                prod(NX, NX, 1)),
        "P'RP, symmetric rank NUA": (N * (P(m, m, NX) + U * P(n, m, n)),
                                     f"BM_Kernel_SymRankUpdate<{NX}, {n}, {m}>"),
        "stacked elimination": (elimination(NU, NX + 1 + NU), f"BM_Kernel_Cholesky<{NU}, {NX}>"),
    }
    return c


def load(path):
    with open(path) as f:
        data = json.load(f)
    out = {}
    for b in data["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        out[b.get("run_name", b["name"])] = b
    return out


def main():
    runs = {}
    for path in sys.argv[1:]:
        runs.update(load(path))
    peak = runs["BM_Kernel_PeakFma"]["GFLOPs"]
    print("| kernel | GFLOP/s | of FMA peak |\n|---|---|---|")
    for name, b in runs.items():
        if name.startswith("BM_Kernel_"):
            short = name.replace("BM_Kernel_", "")
            print(f"| {short} | {b['GFLOPs']:.1f} | {b['GFLOPs'] / peak:.0%} |")
    print()
    print("| figure | flops | time (us) | GFLOP/s | of Z A kernel | kernel-limited GFLOP/s | of it |")
    print("|---|---|---|---|---|---|---|")
    for name, b in runs.items():
        if not (name.startswith("BM_BackwardPass") or name.startswith("BM_GamePass")):
            continue
        N = int(b.get("N", 2))
        T = int(name.split("/")[1]) if "/" in name else 60
        classes = game_pass_classes(N)
        total = T * sum(f for f, _ in classes.values())
        if total != int(b["flops"]):
            sys.exit(f"{name}: the class breakdown {total} != the benchmark's flops {b['flops']}")
        missing = [k for _, k in classes.values() if k not in runs]
        if missing:
            sys.exit(f"{name}: no kernel run for {missing}")
        bound = sum(f for f, _ in classes.values()) / sum(
            f / runs[k]["GFLOPs"] for f, k in classes.values())
        za = runs[classes["Z A by blocks"][1]]["GFLOPs"]
        g = b["GFLOPs"]
        t_us = b["cpu_time"] * {"us": 1, "ms": 1e3, "ns": 1e-3}[b["time_unit"]]
        print(f"| {name} | {total / 1e6:.2f} M | {t_us:.0f} | {g:.1f} | {g / za:.0%} | "
              f"{bound:.1f} | {g / bound:.0%} |")


if __name__ == "__main__":
    main()
