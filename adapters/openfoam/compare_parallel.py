#!/usr/bin/env python3
"""Compares a cloud run on several processors with the same run on one.

    compare_parallel.py PARALLEL_CASE SERIAL_CASE [--cloud kinematicCloud] [--rel 1e-6]
                        [--time T] [--min-moved 1] [--from T0]

Reads the parcels of PARALLEL_CASE's processor*/T/lagrangian/<cloud> (T: the latest time) and of
SERIAL_CASE's T/lagrangian/<cloud>, pairs each parallel parcel (origProc, origId) with the serial
parcel at the same position (to 1e-5 of the domain: the injection numbers parcels per processor,
so the ids differ; each serial parcel is paired once), and
checks that every parcel's G-TAB state (the gtab_* fields written by GTABCloud), its diameter,
nParticle and age agree to the relative tolerance, that the G-TAB age equals the parcel's own
age (no part of a step lost when a parcel changes processor), and that at least --min-moved
parcels sit on another processor than the one they were injected on (with --from T0: the one
that held them at T0, e.g. the start time of a restart). Exits 0 only when all hold.
"""

import math
import re
import sys
from pathlib import Path

FIELDS = ["gtab_y", "gtab_dydt", "gtab_age", "gtab_nc", "gtab_breakupAge", "gtab_broken", "gtab_D0",
          "d", "nParticle", "age"]


def strip_comments(text):
    return re.sub(r"/\*.*?\*/", "", re.sub(r"//[^\n]*", "", text), flags=re.S)


def body(path):
    text = strip_comments(path.read_text())
    return text[text.index("}", text.index("FoamFile")) + 1:]


def parcel_field(path):
    text = body(path)
    m = re.search(r"(\d+)\s*\(([^)]*)\)", text)
    if m:
        return [float(x) for x in m.group(2).split()]
    m = re.search(r"(\d+)\s*\{\s*([^}\s]+)\s*\}", text)  # n{value}
    if m:
        return [float(m.group(2))] * int(m.group(1))
    return []  # 0()


def positions(path):
    """The Cartesian positions of the `positions` file (writeLagrangianPositions, on by default)."""
    return [tuple(float(x) for x in m.groups())
            for m in re.finditer(r"\(\s*([-+0-9.eE]+)\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)\s*\)\s*-?\d+", body(path))]


def parcels(lag):
    if not (lag / "positions").exists():
        return []
    pos = positions(lag / "positions")
    f = {n: parcel_field(lag / n) for n in FIELDS + ["origProcId", "origId"]}
    for n, v in f.items():
        if len(v) != len(pos):
            sys.exit(f"{lag / n}: {len(v)} values for {len(pos)} parcels")
    return [(pos[i], {n: f[n][i] for n in f}) for i in range(len(pos))]


def close(a, b, rel):
    return a == b or abs(a - b) <= rel * max(abs(a), abs(b))


def latest(case):
    times = [p.name for p in case.iterdir() if re.fullmatch(r"[0-9.e+-]+", p.name) and float(p.name) > 0]
    if not times:
        sys.exit(f"{case}: no time directory")
    return max(times, key=float)


def main():
    par, ser = Path(sys.argv[1]), Path(sys.argv[2])
    arg = lambda name, default: sys.argv[sys.argv.index(name) + 1] if name in sys.argv else default
    cloud, rel = arg("--cloud", "kinematicCloud"), float(arg("--rel", "1e-6"))
    min_moved = int(arg("--min-moved", "1"))
    procs = sorted(par.glob("processor[0-9]*"), key=lambda p: int(p.name[9:]))
    if len(procs) < 2:
        sys.exit(f"{par}: fewer than 2 processor directories")
    time = arg("--time", latest(procs[0]))
    first = arg("--from", None)
    holder = {}  # (origProc, origId) -> the processor holding it at --from
    if first is not None:
        for p in procs:
            lag = p / first / "lagrangian" / cloud
            if (lag / "origId").exists():  # decomposePar writes no Cartesian positions: the ids
                for a, b in zip(parcel_field(lag / "origProcId"), parcel_field(lag / "origId")):
                    holder[(int(a), int(b))] = int(p.name[9:])
        if not holder:
            sys.exit(f"{par}: no parcels at {first}")
    serial = parcels(ser / time / "lagrangian" / cloud)
    parallel = []
    for p in procs:
        proc = int(p.name[9:])
        parallel += [(proc, x, f) for x, f in parcels(p / time / "lagrangian" / cloud)]
    bad, moved, keys, paired = [], 0, set(), set()
    if len(parallel) != len(serial) or not serial:
        bad.append(f"{len(parallel)} parcels on {len(procs)} processors, {len(serial)} in serial")
    size = max((abs(c) for x, _ in serial for c in x), default=1.0)
    for proc, x, f in parallel:
        key = (int(f["origProcId"]), int(f["origId"]))
        if key in keys:
            bad.append(f"parcel {key} twice")
        keys.add(key)
        moved += holder.get(key, key[0]) != proc
        dist, j = min(((math.dist(x, y), j) for j, (y, _) in enumerate(serial)), default=(math.inf, -1))
        if j in paired:
            bad.append(f"parcel {key} on processor {proc}: its serial parcel is paired twice")
            continue
        paired.add(j)
        if j < 0:
            continue
        g = serial[j][1]
        # The carrier's linear solvers round differently on 2 ranks: positions agree to ~1e-6.
        if dist > 1e-5 * size:
            bad.append(f"parcel {key} on processor {proc} at {x}: no serial parcel there (nearest {dist:.3g} m)")
        for n in FIELDS:
            if not close(f[n], g[n], rel):
                bad.append(f"parcel {key} on processor {proc}: {n} {f[n]!r}, in serial {g[n]!r}")
        if not close(f["gtab_age"], f["age"], rel):
            bad.append(f"parcel {key}: G-TAB age {f['gtab_age']!r} != the parcel's age {f['age']!r}")
    if moved < min_moved:
        bad.append(f"{moved} parcels changed processor, at least {min_moved} must")
    since = f"held them at {first}" if first is not None else "injected them"
    print(f"{par.name} on {len(procs)} processors at t = {time}: {len(parallel)} parcels ({moved} on another "
          f"processor than the one that {since}) against {ser.name}: {len(bad)} problems")
    for b in bad[:10]:
        print("  " + b)
    if bad:
        sys.exit(1)


if __name__ == "__main__":
    main()
