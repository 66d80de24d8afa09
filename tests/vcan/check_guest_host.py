#!/usr/bin/python3
"""The closed-loop checks of stack_guest_host.sh on a finished run's files (tests/vcan/README.md).

    check_guest_host.py WORK

WORK holds outcome.json (mpog-monitor), trace.csv and plant.log (mpog-plant --trace, --stats, in
the guest), cars.json (that plant's --print-cars: the merge point, the contact distance, each
VESC's ERPM gain and speed lag, which the checks below take from it) and candump0.log
(candump -L vcan0, in the guest). Checks:
  - the outcome: success, no collision, no freeze, car 0 (mpogames) first, min_dist_m above
    contact (2 x the cars' radius), no skewed sample (the guest's clock was set to the host's);
  - the trace: both cars pass the merge point (cars.json's merge_s_m), car 0 first, their closest
    centre distance above contact;
  - candump: SET_RPM, SET_SERVO_POS (PROCESS_SHORT_BUFFER 02 0C) and STATUS frames of VESC 0,
    each at least MIN_FRAMES, and no frame whose id is another controller's;
  - STATUS against the trace: every STATUS of VESC 0 carries an ERPM inside the trace's ERPM
    range over the samples around it (the one before its time - 30 ms to the one after its
    time + 30 ms: the alignment of the two clocks, below) within 50 ERPM;
  - SET_RPM against the trace: the emulator's speed lag (x += (target - x)(1 - exp(-dt / tau)),
    docs/plant.md) run over candump's SET_RPM commands reproduces the trace's ERPM within
    LAG_TOL_ERPM at every sample after the first 0.1 s.
With MPOG_STACK_CHECK=health (the sanitized build, tests/CMakeLists.txt) the services run too slowly
under TCG for the merge's outcome to be theirs (a sanitized tracker in the guest ticked at 9 Hz,
its VESC timed out once and car 0 froze): then the outcome and the trace are judged only for both
cars having been planned and having moved (1 m or more), the skewed samples and candump as
above, and the SET_RPM lag model, which knows no VESC timeout, is printed but not judged.
Candump's stamps are the guest's CLOCK_REALTIME, the trace's t = 0 the release, which plant.log
stamps to the millisecond on the same clock ("...: starting"); under TCG that line can be written
some ms after the release, hence the windows. Exit 1 naming each failed check.
"""
import bisect
import csv
import json
import math
import os
import re
import sys
from datetime import datetime

MIN_FRAMES = 20          # of each kind; a run of >= 2 s at the guest's ~20 Hz sends 40+
ALIGN_S = 0.03           # candump stamp vs plant time: the release log line's lateness under TCG
STATUS_TOL_ERPM = 50
# The lag model's error budget: an alignment error of ALIGN_S at the largest ERPM slope the
# tracker asks for (its stop ramp, 2.5 m/s^2 = 11535 ERPM/s) is 346 ERPM; 400 ERPM = 0.087 m/s.
LAG_TOL_ERPM = 400

work = sys.argv[1]
# The plant's own numbers (mpog-plant --print-cars): contact, the merge point, VESC 0's conversion.
cars = json.load(open(os.path.join(work, "cars.json")))
CONTACT_M = cars["contact_distance_m"]
MERGE_S_M = cars["merge_s_m"]
ERPM_PER_MPS = cars["cars"][0]["speed_to_erpm_gain"]
SPEED_TAU_S = cars["cars"][0]["speed_time_constant_s"]
health = os.environ.get("MPOG_STACK_CHECK", "outcome") == "health"
bad = []


def check(ok, msg):
    if not ok:
        bad.append(msg)


def report(msg):
    print(f"check_guest_host: {msg}")


o = json.load(open(f"{work}/outcome.json"))
if health:
    for k, c in enumerate(o.get("cars") or []):
        check(c.get("last_plan_s") is not None, f"outcome: car {k} never planned")
else:
    check(o.get("success") is True, f"outcome: success {o.get('success')}")
    check(o.get("collision") is False, f"outcome: collision {o.get('collision')}")
    check(o.get("freeze") is False, f"outcome: freeze {o.get('freeze')}")
    check(o.get("merge_order") == "ego_first",
          f"outcome: merge_order {o.get('merge_order')} (expected ego_first: car 0, mpogames)")
    check((o.get("min_dist_m") or 0) > CONTACT_M,
          f"outcome: min_dist_m {o.get('min_dist_m')} <= {CONTACT_M}")
# The guest's clock was stepped to the host's (clock_sync.py, ~0.5 ms left): no sample of either
# side may look stamped beyond the trackers' declared skew (50 ms).
for k, c in enumerate(o.get("cars") or []):
    check(c.get("skewed_samples") == 0, f"outcome: car {k}: {c.get('skewed_samples')} skewed samples")
check(len(o.get("cars") or []) == 2, f"outcome: {len(o.get('cars') or [])} cars")

rows = {0: [], 1: []}
with open(f"{work}/trace.csv") as f:
    for r in csv.DictReader(f):
        rows.setdefault(int(r["car_id"]), []).append(r)
passed = {}
for k in (0, 1):
    check(len(rows[k]) >= 20, f"trace: car {k} has {len(rows[k])} rows")
    for r in rows[k]:
        if float(r["s_m"]) >= MERGE_S_M:
            passed[k] = float(r["t_s"])
            break
closest = math.inf
for a, b in zip(rows[0], rows[1]):
    closest = min(closest, math.hypot(float(a["px_m"]) - float(b["px_m"]),
                                      float(a["py_m"]) - float(b["py_m"])))
if health:
    for k in (0, 1):
        moved = float(rows[k][-1]["s_m"]) - float(rows[k][0]["s_m"]) if rows[k] else 0.0
        check(moved >= 1.0, f"trace: car {k} moved {moved:.2f} m")
else:
    check(0 in passed and 1 in passed, f"trace: not both cars past the merge point (passed: {passed})")
    if 0 in passed and 1 in passed:
        check(passed[0] < passed[1], f"trace: car 1 passed the merge point first ({passed})")
    check(closest > CONTACT_M, f"trace: closest centre distance {closest:.3f} m <= {CONTACT_M} m")
report(f"trace: {len(rows[0])} samples a car; car 0 past the merge point at {passed.get(0)} s, "
       f"car 1 at {passed.get(1)} s; closest {closest:.3f} m")

# candump -L: "(SECONDS.USEC) vcan0 ID#DATA"; a VESC frame's id is (packet << 8) | controller id.
NAMES = {3: "SET_RPM", 8: "PROCESS_SHORT_BUFFER", 9: "STATUS", 16: "STATUS_4", 27: "STATUS_5"}
frames = []
for line in open(f"{work}/candump0.log"):
    m = re.fullmatch(r"\((\d+\.\d+)\) vcan0 ([0-9A-F]{8})#([0-9A-F]*)", line.strip())
    check(m is not None, f"candump: unexpected line '{line.strip()}'")
    if m:
        frames.append((float(m.group(1)), int(m.group(2), 16), bytes.fromhex(m.group(3))))
count = {}
for _, fid, _ in frames:
    count[fid] = count.get(fid, 0) + 1
others = {f"{fid:08X}": c for fid, c in count.items() if fid & 0xFF != 0}
check(not others, f"candump vcan0: frames for other controller ids: {others}")
for pkt in (3, 8, 9):
    check(count.get(pkt << 8, 0) >= MIN_FRAMES, f"candump vcan0: {count.get(pkt << 8, 0)} {NAMES[pkt]} frames")
servo = sum(1 for _, fid, d in frames if fid == 8 << 8 and d[:3] == bytes([0, 2, 0x0C]))
check(servo >= MIN_FRAMES, f"candump vcan0: {servo} SET_SERVO_POS frames")
report(f"candump vcan0: {len(frames)} frames: " +
       ", ".join(f"{NAMES.get(fid >> 8, hex(fid >> 8))} {c}" for fid, c in sorted(count.items())))

release = None
for line in open(f"{work}/plant.log"):
    if line.startswith("[") and line.rstrip().endswith("starting"):
        release = datetime.strptime(line[1:24], "%Y-%m-%d %H:%M:%S.%f").timestamp()
        break
check(release is not None, "plant.log: no release line ('...: starting')")
tr = [(float(r["t_s"]), float(r["erpm"])) for r in rows[0]]
if release is not None and len(tr) >= 2:
    ts = [t for t, _ in tr]

    def around(t):  # the trace's ERPM range from the sample before t - ALIGN_S to the one after t + ALIGN_S
        i = max(0, bisect.bisect_left(ts, t - ALIGN_S) - 1)
        j = min(len(tr), bisect.bisect_right(ts, t + ALIGN_S) + 1)
        return [e for _, e in tr[i:j]]

    worst, n = 0.0, 0
    for t, fid, d in frames:
        pt = t - release
        if fid != 9 << 8 or pt < ts[0] + ALIGN_S or pt > ts[-1] - ALIGN_S:
            continue
        erpm = int.from_bytes(d[0:4], "big", signed=True)
        w = around(pt)
        n += 1
        worst = max(worst, min(w) - erpm, erpm - max(w), 0.0)
    check(n >= MIN_FRAMES, f"STATUS vs trace: only {n} STATUS frames of VESC 0 inside the trace")
    check(worst <= STATUS_TOL_ERPM, f"STATUS vs trace: a STATUS ERPM {worst:.0f} outside the trace's range around it")
    cmds = [(t - release, int.from_bytes(d[0:4], "big", signed=True)) for t, fid, d in frames
            if fid == 3 << 8]
    x, prev, target, ci, worst_c = tr[0][1], tr[0][0], None, 0, 0.0
    while ci < len(cmds) and cmds[ci][0] <= prev:
        target = cmds[ci][1]
        ci += 1
    for t, e in tr[1:]:
        while True:
            nxt = cmds[ci][0] if ci < len(cmds) else math.inf
            to = min(nxt, t)
            if target is not None:
                x += (target - x) * (1.0 - math.exp(-(to - prev) / SPEED_TAU_S))
            prev = to
            if nxt > t:
                break
            target = cmds[ci][1]
            ci += 1
        if t > 0.1:
            worst_c = max(worst_c, abs(x - e))
    check(len(cmds) >= MIN_FRAMES, f"SET_RPM vs trace: only {len(cmds)} commands")
    check(health or worst_c <= LAG_TOL_ERPM,
          f"SET_RPM vs trace: the lag model over the commands is {worst_c:.0f} ERPM off the trace")
    report(f"car 0: {n} STATUS frames within {worst:.0f} ERPM of the trace's range around them; the "
           f"{len(cmds)} SET_RPM commands through the {SPEED_TAU_S:g} s lag reproduce the trace's ERPM within "
           f"{worst_c:.0f} ERPM ({worst_c / ERPM_PER_MPS:.3f} m/s); top speed "
           f"{max(e for _, e in tr) / ERPM_PER_MPS:.2f} m/s")
for b in bad:
    print(f"check_guest_host: FAIL: {b}", file=sys.stderr)
sys.exit(1 if bad else 0)
