#!/usr/bin/env bash
# Where the time goes: callgrind profiles of Google Benchmark cases (issue 17; docs/core.md,
# "Where the time goes (callgrind)").
#
# Usage: bench/profile.sh BIN_DIR [FILTER...]
#   BIN_DIR  the build's executables (build/bin)
#   FILTER   [BINARY:]REGEX, a --benchmark_filter for BINARY (default mpog-bench), e.g.
#            '^BM_ColdSolve/0$' or 'mpog-cars-bench:^BM_GamePassMerge3/60$'. One profile per
#            filter; a filter that matches several cases profiles them together. Without
#            filters: the two-car merge's cold solve, warm re-solve and MaxEnt game pass
#            ('^BM_ColdSolve/0$' '^BM_WarmResolve/0$' '^BM_BackwardPass$').
# Environment:
#   MIN_TIME=0.05  --benchmark_min_time (Google Benchmark >= 1.8 warns without a unit: 0.05s)
#   TOP=10         rows of the self-cost table
#   TOP_INCL=0     rows of a second table, the largest inclusive costs below the benchmark body
#   KEEP=DIR       keep the callgrind files in DIR (default: a temporary folder, removed)
#
# Prints per filter a markdown table of the top functions by self cost (callgrind_annotate
# --inclusive=no) with their inclusive cost (--inclusive=yes), both as a share of the
# instructions (Ir) of the timed region only. Callgrind dumps a profile part after every
# benchmark::State::ResumeTiming and before every PauseTiming (StartKeepRunning and
# FinishKeepRunning call them), so the parts ending at a PauseTiming are exactly the region the
# benchmark times: the loop's iterations, without the fixture, the untimed set-up inside
# PauseTiming/ResumeTiming, the library or the process start. Their Ir summed is the 100 %;
# divided by the iterations of every run (the library's estimation runs included, read from
# its --v=2 log) it is the Ir per iteration. Instruction counts are deterministic; callgrind
# times are not measured. Names are demangled, stripped of namespaces (mpog, Eigen, std),
# parameter lists and [clone] suffixes; Eigen's expression templates are written as the
# assignment they evaluate (RxC: a fixed-size matrix, '·' a lazy product, '*' a default one);
# rows with the same short name are merged (self costs summed; inclusive costs summed less the
# calls from one to another, callgrind_annotate --tree=calling).
#
# Exit status: 0, 1 if a run fails, 2 on bad usage or when valgrind, callgrind_annotate,
# python3 or a benchmark binary is missing.
set -euo pipefail

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0" >&2; }
die2() { echo "profile.sh: $*" >&2; exit 2; }

[[ $# -ge 1 ]] || { usage; exit 2; }
[[ $1 != -h && $1 != --help ]] || { usage; exit 0; }
bin_dir=$1
shift
[[ -d $bin_dir ]] || die2 "BIN_DIR '$bin_dir' is not a directory"
for tool in valgrind callgrind_annotate python3; do
  command -v "$tool" >/dev/null 2>&1 || die2 "$tool not found (Debian: apt-get install valgrind python3)"
done

filters=("$@")
[[ ${#filters[@]} -gt 0 ]] || filters=('^BM_ColdSolve/0$' '^BM_WarmResolve/0$' '^BM_BackwardPass$')

# Check every binary before the first (slow) run.
for f in "${filters[@]}"; do
  bin=mpog-bench
  [[ $f =~ ^(mpog-[a-z-]+): ]] && bin=${BASH_REMATCH[1]}
  [[ -x $bin_dir/$bin ]] || die2 "benchmark binary '$bin_dir/$bin' not found or not executable (build it: cmake --build --preset release --target $bin)"
done

min_time=${MIN_TIME:-0.05}
top=${TOP:-10}
top_incl=${TOP_INCL:-0}
if [[ -n ${KEEP:-} ]]; then
  work=$KEEP
  mkdir -p "$work"
else
  work=$(mktemp -d "${TMPDIR:-/tmp}/mpog-profile.XXXXXX")
  trap 'rm -rf "$work"' EXIT
fi

n=0
for f in "${filters[@]}"; do
  n=$((n + 1))
  bin=mpog-bench
  regex=$f
  if [[ $f =~ ^(mpog-[a-z-]+):(.*)$ ]]; then
    bin=${BASH_REMATCH[1]}
    regex=${BASH_REMATCH[2]}
  fi
  dir=$work/$n
  rm -rf "$dir"
  mkdir -p "$dir"
  cmd=(valgrind --tool=callgrind --callgrind-out-file="$dir/cg.out"
       '--dump-after=benchmark::State::ResumeTiming*'
       '--dump-before=benchmark::State::PauseTiming*'
       "$bin_dir/$bin" --benchmark_filter="$regex" --benchmark_min_time="$min_time" --v=2)
  echo "profile.sh: [$n/${#filters[@]}] $bin --benchmark_filter='$regex' under callgrind" >&2
  if ! "${cmd[@]}" >"$dir/bench.txt" 2>"$dir/valgrind.txt"; then
    echo "profile.sh: the run failed; its last lines ($dir/valgrind.txt):" >&2
    tail -n 20 "$dir/valgrind.txt" >&2
    exit 1
  fi
  python3 - "$dir" "$bin" "$bin_dir/$bin" "$regex" "$min_time" "$top" "$top_incl" <<'PY'
import glob, os, re, subprocess, sys

d, binary, exe, regex, min_time, top, top_incl = sys.argv[1:]
top, top_incl = int(top), int(top_incl)

# Iterations of every run (estimation runs included): the library's --v=2 log.
log = open(os.path.join(d, "valgrind.txt"), errors="replace").read()
runs = re.findall(r"Running (.+?) for (\d+)\s*$", log, re.M)
names = sorted({r[0] for r in runs})
iterations = sum(int(r[1]) for r in runs)
if not runs:
    sys.exit(f"profile.sh: no benchmark matched '{regex}' (or no --v=2 log in {d}/valgrind.txt)")

# The timed parts: those dumped before a PauseTiming.
parts = []
for p in sorted(glob.glob(os.path.join(d, "cg.out*"))):
    with open(p, errors="replace") as fh:
        head = "".join(fh.readline() for _ in range(20))
    if re.search(r"^desc: Trigger: --dump-before=\S*PauseTiming", head, re.M):
        parts.append(p)
if not parts:
    sys.exit("profile.sh: no timed profile part (no dump before benchmark::State::PauseTiming)")

# A part dumped while functions are active has 'calls=0' records: those frames' calls in
# progress. callgrind_annotate 3.19 counts them as the caller's self cost, so drop them (and
# note the frames: the benchmark body's callers, left out of the inclusive table).
def strip_active(src, dst, frames):
    fn_names, cur, callee = {}, None, None
    with open(src, errors="replace") as fi, open(dst, "w") as fo:
        skip = False
        for line in fi:
            if skip:
                skip = False
                continue
            m = re.match(r"(c?)fn=\((\d+)\)(?: (.*))?$", line.rstrip("\n"))
            if m:
                if m.group(3) is not None:
                    fn_names[m.group(2)] = m.group(3)
                if m.group(1):
                    callee = fn_names.get(m.group(2))
                else:
                    cur = fn_names.get(m.group(2))
            elif line.startswith("fn="):
                cur = line[3:].rstrip("\n")
            elif line.startswith("cfn="):
                callee = line[4:].rstrip("\n")
            if line.startswith("calls=0 "):
                frames.update((cur, callee))
                skip = True
                continue
            fo.write(line)

row = re.compile(r"^\s*([\d,]+) \(\s*[\d.]+%\)\s+(?:([*>])\s+)?(.*?)\s*$")
def fn_name(name):
    name = re.sub(r" \[[^\[\]]*\]$", "", name)          # the object file
    name = re.sub(r" \([\d,]+x\)$", "", name)           # a call count (--tree)
    return name.split(":", 1)[1] if ":" in name else name  # 'file:function'

def annotate(path, inclusive):
    """callgrind_annotate's function table: self costs (inclusive=no), or inclusive costs and
    the call edges between functions (inclusive=yes, --tree=calling)."""
    args = ["callgrind_annotate", f"--inclusive={inclusive}", "--threshold=100", "--auto=no"]
    if inclusive == "yes":
        args.append("--tree=calling")
    out = subprocess.run(args + [path], check=True, capture_output=True, text=True).stdout
    costs, edges, in_table, cur = {}, {}, False, None
    for line in out.splitlines():
        if "file:function" in line:
            in_table = True
            continue
        m = row.match(line) if in_table else None
        if not m:
            continue
        v, mark, name = int(m.group(1).replace(",", "")), m.group(2), fn_name(m.group(3))
        if mark == ">":
            if cur is not None and name != cur:
                edges[cur, name] = edges.get(cur, 0) + v
            continue
        cur = name
        # One function split over inlined files: self costs add up, the inclusive cost is the
        # largest entry (the one its callers' calls go to).
        costs[name] = costs.get(name, 0) + v if inclusive == "no" else max(costs.get(name, 0), v)
    return costs, edges

total, self_ir, incl_ir, edges, frames = 0, {}, {}, {}, set()
for p in parts:
    with open(p, errors="replace") as fh:
        total += int(re.search(r"^totals: (\d+)", fh.read(), re.M).group(1))
    tmp = p + ".stripped"
    strip_active(p, tmp, frames)
    for k, v in annotate(tmp, "no")[0].items():
        self_ir[k] = self_ir.get(k, 0) + v
    costs, calls = annotate(tmp, "yes")
    for k, v in costs.items():
        incl_ir[k] = incl_ir.get(k, 0) + v
    for k, v in calls.items():
        edges[k] = edges.get(k, 0) + v
    os.remove(tmp)

# ---- readable names -------------------------------------------------------------------
def split_top(s, sep=","):
    """Split s at top-level separators (outside <> and ())."""
    out, depth, cur = [], 0, ""
    for ch in s:
        if ch in "<(":
            depth += 1
        elif ch in ">)":
            depth -= 1
        if ch == sep and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    out.append(cur.strip())
    return out

def parse(s):
    """'head<args>::rest' -> (head, [args], rest) at the first top-level '<'."""
    s = s.strip()
    i = s.find("<")
    if i < 0 or s.startswith("operator"):
        return s, None, ""
    depth = 0
    for j in range(i, len(s)):
        if s[j] == "<":
            depth += 1
        elif s[j] == ">":
            depth -= 1
            if depth == 0:
                return s[:i], split_top(s[i + 1:j]), s[j + 1:]
    return s, None, ""

def base(head):
    return re.sub(r"^(const )?(Eigen::)?(internal::)?", "", head.strip()).replace(" const", "")

def expr(s):
    """An Eigen expression type as a formula: 16x16, 8x8 block, A·B, A'."""
    s = s.strip().replace(" const", "")
    head, args, rest = parse(s)
    h = base(head)
    if args is None:
        return ty(s)
    if h == "Matrix" and len(args) >= 3 and args[1].isdigit() and args[2].isdigit():
        return f"{args[1]}x{args[2]}"
    if h == "Matrix":
        return "dyn matrix"
    if h in ("evaluator", "Ref", "MatrixBase", "DenseBase", "PlainObjectBase"):
        return expr(args[0])
    if h == "Map":
        return expr(args[0])
    if h == "Block" and len(args) >= 3:
        return f"{args[1]}x{args[2]} block" if args[1].isdigit() else "block"
    if h == "Transpose":
        e = expr(args[0])
        return (f"({e})'" if " " in e else f"{e}'")
    if h == "Product":  # option 1: a lazy (coefficient-based) product, 0: the default one
        op = "·" if len(args) > 2 and args[2].strip() == "1" else "*"
        return f"{expr(args[0])} {op} {expr(args[1])}"
    if h == "CwiseNullaryOp":
        return "constant"
    if h == "CwiseUnaryOp":
        op = base(parse(args[0])[0])
        return f"-({expr(args[1])})" if "opposite" in op else f"{op}({expr(args[1])})"
    if h == "CwiseBinaryOp":
        op = base(parse(args[0])[0])
        sym = {"scalar_sum_op": "+", "scalar_difference_op": "-", "scalar_product_op": "∘"}
        return f"({expr(args[1])} {sym.get(op, op)} {expr(args[2])})"
    if h == "SelfAdjointView" or h == "TriangularView":
        return f"{h}({expr(args[0])})"
    return h

ASSIGN_OPS = {"assign_op": "=", "add_assign_op": "+=", "sub_assign_op": "-="}

def ty(s):
    """A C++ type, shortened: namespaces off, Eigen matrices as RxC."""
    s = re.sub(r"Eigen::Matrix<double, (\d+), (\d+), \d+, \d+, \d+ ?>", r"\1x\2", s)
    s = re.sub(r"\b(mpog|Eigen|internal|std)::", "", s)
    s = s.replace("(anonymous namespace)::", "")
    s = re.sub(r"GameDims<(\d+), (\d+), (\d+) ?>", r"GameDims<\1,\2,\3>", s)
    s = re.sub(r"\s+>", ">", s)
    return s

FAMILIES = [  # (regex on the name without namespaces, short name)
    (r"^(general_matrix_matrix_product|gebp_kernel|gemm_functor|parallelize_gemm|"
     r"level3_blocking)", "Eigen GEMM (general_matrix_matrix_product, gebp_kernel)"),
    (r"^gemm_pack_(lhs|rhs)", "Eigen GEMM/TRSM operand packing (gemm_pack_lhs, gemm_pack_rhs)"),
    (r"^(general_matrix_vector_product|gemv_dense_selector)",
     "Eigen GEMV (general_matrix_vector_product, gemv_dense_selector)"),
    (r"^triangular_solve_matrix", "Eigen triangular solve, matrix RHS (triangular_solve_matrix)"),
    (r"^(triangular_solve_vector|triangular_solver_selector)",
     "Eigen triangular solve, vector RHS (triangular_solve_vector)"),
    (r"^(llt_inplace|LLT<)", "Eigen LLT (llt_inplace)"),
    (r"^(LDLT<|ldlt_inplace)", "Eigen LDLT"),
    (r"^(malloc|free|cfree|_int_malloc|_int_free|_int_realloc|realloc|calloc|"
     r"malloc_consolidate|unlink_chunk|tcache_\w+|operator new|operator delete|"
     r"aligned_malloc|aligned_free|handmade_aligned_\w+|posix_memalign|_mid_memalign|"
     r"_int_memalign)\b", "allocation (malloc, free, new, delete)"),
    (r"^__mem(set|cpy|move)\w*|^mem(set|cpy|move)$", None),  # per routine, see below
]

def short(name):
    s = name.strip()
    s = re.sub(r"( \[clone [^\]]*\])+$", "", s)
    s = re.sub(r"@@?GLIBC\S*$", "", s)
    m = re.match(r"^(__mem(set|cpy|move)|mem(set|cpy|move))", s)
    if m:
        return f"{m.group(2) or m.group(3)} (libc)"
    if re.match(r"^__\w+_fma$", s):
        return s[2:-4] + " (libm)"
    # Drop the parameter list (the last top-level '(...)') and a trailing ' const'.
    s = re.sub(r" const$", "", s)
    if s.endswith(")"):
        depth = 0
        for i in range(len(s) - 1, -1, -1):
            if s[i] == ")":
                depth += 1
            elif s[i] == "(":
                depth -= 1
                if depth == 0:
                    if not s[:i].endswith("operator"):
                        s = s[:i]
                    break
    s = re.sub(r" const$", "", s)
    # A return type before the name (template functions): drop it.
    parts = split_top(s, " ")
    if len(parts) > 1 and not parts[-2].endswith("operator"):
        s = parts[-1]
    bare = re.sub(r"^(Eigen::)?(internal::)?", "", s)
    for pat, label in FAMILIES:
        if label and re.match(pat, bare):
            return label
    head, args, rest = parse(bare)
    h = base(head)
    if h == "call_dense_assignment_loop" and args and len(args) >= 3:
        return f"Eigen assign {expr(args[0])} {ASSIGN_OPS.get(base(parse(args[2])[0]), '=')} {expr(args[1])}"
    if h == "generic_dense_assignment_kernel" and args and len(args) >= 3:
        return f"Eigen assign {expr(args[0])} {ASSIGN_OPS.get(base(parse(args[2])[0]), '=')} {expr(args[1])}"
    if h in ("dense_assignment_loop", "call_assignment_no_alias", "Assignment",
             "call_assignment", "call_restricted_packet_assignment_no_alias") and args:
        k, kargs, _ = parse(args[0])
        if base(k) == "generic_dense_assignment_kernel" and kargs and len(kargs) >= 3:
            return (f"Eigen assign {expr(kargs[0])} "
                    f"{ASSIGN_OPS.get(base(parse(kargs[2])[0]), '=')} {expr(kargs[1])}")
        if len(args) >= 2:
            op = ASSIGN_OPS.get(base(parse(args[2])[0]), "=") if len(args) >= 3 else "="
            return f"Eigen assign {expr(args[0])} {op} {expr(args[1])}"
    return ty(s)

def merge(costs, edges=None):
    """Costs by short name. Inclusive costs (with the call edges): the members' sum less the
    calls from one member to another, so that none is counted twice."""
    out = {}
    for k, v in costs.items():
        sk = short(k)
        out[sk] = out.get(sk, 0) + v
    for (a, b), v in (edges or {}).items():
        sa = short(a)
        if sa == short(b) and sa in out:
            out[sa] -= v
    return out

frames_short = {short(f) for f in frames if f}
self_s, incl_s = merge(self_ir), merge(incl_ir, edges)

def pct(v):
    return f"{100.0 * v / total:.1f}"

def fmt(v):
    return f"{v / 1e6:.2f} M" if v >= 1e5 else f"{v:,}"

def cell(name):
    return name.replace("|", "\\|")

print(f"### {binary} `{regex}` ({', '.join(names)})")
print()
print(f"Timed region: {total:,} Ir over {iterations} iteration{'s' if iterations != 1 else ''} "
      f"({len(parts)} profile part{'s' if len(parts) != 1 else ''}): **{round(total / iterations):,} Ir per iteration** "
      f"({fmt(total / iterations)}).")
entry = sorted(((v, k) for k, v in incl_s.items() if k not in frames_short), reverse=True)
if entry:
    print(f"Entry point (the largest inclusive cost below the benchmark body): "
          f"`{cell(entry[0][1])}`, {pct(entry[0][0])} % of it.")
print()
print(f"    valgrind --tool=callgrind --dump-after='benchmark::State::ResumeTiming*' "
      f"--dump-before='benchmark::State::PauseTiming*' {exe} "
      f"--benchmark_filter='{regex}' --benchmark_min_time={min_time} --v=2")
print()
print("| function | self Ir % | inclusive Ir % |")
print("|---|---:|---:|")
for name, v in sorted(self_s.items(), key=lambda kv: (-kv[1], kv[0]))[:top]:
    inc = incl_s.get(name)
    print(f"| {cell(name)} | {pct(v)} | {pct(inc) if inc is not None else '—'} |")
print()
if top_incl > 0:
    print("| function (largest inclusive, below the body) | inclusive Ir % | self Ir % |")
    print("|---|---:|---:|")
    for v, name in entry[:top_incl]:
        print(f"| {cell(name)} | {pct(v)} | {pct(self_s.get(name, 0))} |")
    print()
PY
done
