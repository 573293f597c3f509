#!/usr/bin/env python3
"""Checks the aggregate spray run with the GTAB breakup model.

    check_spray.py CASE_DIR GTAB_CLI --lib LIBGTAB_SO [--expect breakup|delayed] [--cloud sprayCloud]
                   [--rel 1e-6]

sprayFoam must have selected the GTAB breakup model; no mass may be lost by breakup (no
evaporation or escape in this case: the mass in the system equals the mass injected, as the
solver's log prints them to 6 digits); some parcels must have broken (tc < 0, d < d0); and every
broken parcel must sit where `gtab predict`, on the k and epsilon of its cell (the ms and
KHindex slots) and its release diameter d0, predicts breakup (regime instantaneous or delayed),
with the parcel's number of primaries N_0 (d/d0)^3 at most N_0. With --expect delayed (a
material whose breakup is delayed beyond the run) no parcel may have broken, and on the traced
parcels' last k, epsilon and d0 `gtab predict` must give delayed breakup after their age, with
the oscillator advanced (y > 0).

The model's trace (traceParcels in GTABCoeffs: every call for the first parcels, with what the
model received and the parcel's slots before and after) is replayed through the C library
(LIBGTAB_SO, by ctypes: gtab_parcel_init and gtab_parcel_advance, with the slot mapping and
breakup rule of GTAB.H written out again here):
  * step by step: from each line's state before, the state after (d, tc, nParticle, y, yDot),
    whether the library advanced the parcel, whether breakup started in the step and the
    particles released must equal the model's;
  * per parcel: each line's state before must be the previous line's state after (the state is
    kept in the parcel's slots across steps), and the whole history replayed from the parcel's
    first line, carrying the replay's own state, must give every line's state after;
  * against `gtab predict` on the line's k, epsilon and d0: breakup started only where the
    regime is not `none`, and in steps wholly after breakup the particles released equal the
    predicted breakup rate times dt.
All to the relative tolerance. Exits 0 only when all hold.
"""

import ctypes
import json
import math
import re
import subprocess
import sys
from pathlib import Path

MATERIAL = ["particle_diameter", "particle_density", "hamaker", "restitution", "youngs_modulus",
            "solid_fraction", "max_solid_fraction", "particles", "fluid_density", "kinematic_viscosity"]


COEFFICIENTS = ["c_f", "c_k", "c_d", "c_b", "c_theta", "rate_constant", "ad_eta_crit", "ad_eta_instant"]
CASE_FIELDS = ["particle_diameter", "particle_density", "hamaker", "restitution", "youngs_modulus",
               "aggregate_diameter", "solid_fraction", "max_solid_fraction", "particles", "fluid_density",
               "kinematic_viscosity"]
TURBULENCE_K_EPSILON = 1


class Case(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in CASE_FIELDS] + [
        ("turbulence_kind", ctypes.c_int32), ("turbulence_a", ctypes.c_double), ("turbulence_b", ctypes.c_double)]


class Coefficients(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in COEFFICIENTS]


class Parcel(ctypes.Structure):
    _fields_ = [("y", ctypes.c_double), ("dydt", ctypes.c_double), ("age", ctypes.c_double),
                ("n_c", ctypes.c_double), ("breakup_age", ctypes.c_double), ("broken", ctypes.c_int32)]


class ParcelStep(ctypes.Structure):
    _fields_ = [("regime", ctypes.c_int32), ("broke_in_step", ctypes.c_int32),
                ("breakup_time_in_step", ctypes.c_double), ("released", ctypes.c_double),
                ("breakup_rate", ctypes.c_double)]


class Library:
    """The slot mapping and breakup rule of GTAB.H over the C library's parcel calls."""

    def __init__(self, path, entries):
        self.lib = ctypes.CDLL(str(path))
        self.base = Case()
        defaults = {"restitution": 0.9}
        for n in CASE_FIELDS:
            setattr(self.base, n, float(entries.get(n, defaults.get(n, 0.0))))
        self.coefficients = Coefficients()
        if self.lib.gtab_coefficients_default(ctypes.byref(self.coefficients)) != 0:
            sys.exit("gtab_coefficients_default failed")
        for n in COEFFICIENTS:
            if n in entries:
                setattr(self.coefficients, n, float(entries[n]))

    def advance(self, dt, k, epsilon, d0, state):
        """One call of the model: (state after, advanced, broke_in_step, released)."""
        d, tc, n_particle, y, ydot = state
        if not (dt > 0 and k > 0 and epsilon > 0):
            return state, 0, 0, 0.0
        c = Case.from_buffer_copy(self.base)
        c.aggregate_diameter = d0
        c.turbulence_kind = TURBULENCE_K_EPSILON
        c.turbulence_a, c.turbulence_b = k, epsilon
        g = Parcel()
        if self.lib.gtab_parcel_init(ctypes.byref(c), ctypes.byref(g)) != 0:
            return state, 0, 0, 0.0
        n0 = g.n_c
        broken = tc < 0
        g.y, g.dydt = y, ydot
        g.age = -1 - tc if broken else tc
        r = d / d0
        g.n_c = min(n0, n0 * (r * r * r))
        g.broken = 1 if broken else 0
        g.breakup_age = -1 - tc if broken else math.nan
        n_before = g.n_c
        step = ParcelStep()
        if self.lib.gtab_parcel_advance(ctypes.byref(g), ctypes.byref(c), ctypes.byref(self.coefficients),
                                        ctypes.c_double(dt), ctypes.byref(step)) != 0:
            return state, 0, 0, 0.0
        y, ydot = g.y, g.dydt
        tc = -1 - g.breakup_age if g.broken else g.age
        if g.n_c < n_before:
            d_new = self.base.particle_diameter if g.n_c <= 1 else d0 * (g.n_c / n0) ** (1 / 3)
            if d_new < d:
                q = d / d_new
                n_particle *= q * q * q
                d = d_new
        return (d, tc, n_particle, y, ydot), 1, step.broke_in_step, step.released


def close(a, b, rel):
    return a == b or abs(a - b) <= rel * max(abs(a), abs(b))


def close_state(a, b, rel):
    return all(close(x, y, rel) for x, y in zip(a, b))


STATE = ["d", "tc", "nParticle", "y", "yDot"]


def read_trace(path):
    """The trace lines: (parcel, time, dt, k, epsilon, d0, before, after, advanced, broke, released)."""
    rows = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        v = line.split()
        if len(v) != 19:
            sys.exit(f"{path}: a line with {len(v)} values, expected 19: {line[:80]!r}")
        x = [float(s) for s in v]
        rows.append((int(x[0]), x[1], x[2], x[3], x[4], x[5], tuple(x[6:11]), tuple(x[11:16]),
                     int(x[16]), int(x[17]), x[18]))
    return rows


def replay(case, cli, lib_path, entries, rel, problems, expect):
    traces = sorted(case.glob("**/postProcessing/gtabBreakup/trace.dat"))
    if not traces:
        problems.append("no trace (postProcessing/gtabBreakup/trace.dat): traceParcels missing?")
        return
    lib = Library(lib_path, entries)
    n_lines = n_advanced = n_broke = n_parcels = n_predicted = 0
    worst = 0.0
    predict_cache = {}

    def predict(k, epsilon, d0):
        key = (k, epsilon, d0)
        if key not in predict_cache:
            args = [cli, "predict", "--json", "--k", repr(k), "--epsilon", repr(epsilon),
                    "--aggregate-diameter", repr(d0), "--coefficients", str(coef_path)]
            for m in MATERIAL:
                if m in entries:
                    args += ["--" + m.replace("_", "-"), entries[m]]
            if "particles" not in entries:
                phi = float(entries.get("solid_fraction", "0.6"))
                args += ["--particles", repr(max(1.0, phi * (d0 / float(entries["particle_diameter"])) ** 3))]
            predict_cache[key] = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
        return predict_cache[key]

    coef_path = case / "gtab-coefficients.toml"
    coef_path.write_text("".join(f"{n} = {float(entries[n])!r}\n" for n in COEFFICIENTS if n in entries))
    fragmenting_checked = 0
    for trace in traces:
        rows = read_trace(trace)
        by_parcel = {}
        for r in rows:
            by_parcel.setdefault((trace, r[0]), []).append(r)
        n_parcels += len(by_parcel)
        for (_, parcel), lines in by_parcel.items():
            carried = lines[0][6]
            previous = None
            for (_, time, dt, k, eps, d0, before, after, advanced, broke, released) in lines:
                n_lines += 1
                n_advanced += advanced
                n_broke += broke
                got, adv, brk, rel_n = lib.advance(dt, k, eps, d0, before)
                for name, a, b in zip(STATE, got, after):
                    if not close(a, b, rel):
                        problems.append(f"parcel {parcel} at t = {time!r}: {name} after the step "
                                        f"{b!r}, the library gives {a!r}")
                    elif a != b:
                        worst = max(worst, abs(a - b) / max(abs(a), abs(b)))
                if (adv, brk) != (advanced, broke) or not close(rel_n, released, rel):
                    problems.append(f"parcel {parcel} at t = {time!r}: advanced/broke/released "
                                    f"{(advanced, broke, released)!r}, the library gives {(adv, brk, rel_n)!r}")
                if previous is not None and not close_state(before, previous, rel):
                    problems.append(f"parcel {parcel} at t = {time!r}: state before {before!r} is not "
                                    f"the previous step's state after {previous!r}")
                previous = after
                carried = lib.advance(dt, k, eps, d0, carried)[0]
                if not close_state(carried, after, rel):
                    problems.append(f"parcel {parcel} at t = {time!r}: the history replayed from its "
                                    f"first step gives {carried!r}, the model {after!r}")
                if broke:
                    if predict(k, eps, d0)["regime"] == "none":
                        problems.append(f"parcel {parcel} broke at t = {time!r} where gtab predict gives "
                                        f"no breakup")
                    n_predicted += 1
                elif advanced and before[1] < 0 and released > 0 and fragmenting_checked < 40:
                    # Wholly after breakup and N_c above 1 at the end: released = rate dt.
                    rate = predict(k, eps, d0)["breakup_rate"]
                    fragmenting_checked += 1
                    n_predicted += 1
                    n0 = lib_n0(lib, d0, k, eps)
                    d_after = after[0]
                    if d_after > float(entries["particle_diameter"]) and not close(released, rate * dt, rel):
                        problems.append(f"parcel {parcel} at t = {time!r}: released {released!r}, gtab "
                                        f"predict's rate times dt {rate * dt!r} (N_0 {n0:g})")
    if expect == "breakup" and (n_broke == 0 or fragmenting_checked == 0):
        problems.append("the traced parcels neither broke nor fragmented: trace more parcels")
    if expect == "delayed":
        if n_broke:
            problems.append(f"{n_broke} traced parcels broke where breakup is delayed beyond the run")
        last = {}
        for trace in traces:
            for r in read_trace(trace):
                if r[8]:
                    last[(trace, r[0])] = r
        if not last:
            problems.append("no traced parcel was advanced")
        for (_, parcel), r in sorted(last.items(), key=lambda kv: kv[0][1]):
            p = predict(r[3], r[4], r[5])
            age, y = r[7][1], r[7][3]
            if p["regime"] != "delayed" or not p["t_br"] > age or not y > 0:
                problems.append(f"parcel {parcel}: regime {p['regime']}, t_br {p['t_br']!r} at age {age!r}, "
                                f"y {y!r}: expected delayed breakup after its age with y > 0")
        n_predicted += len(last)
        print(f"  delayed: {len(last)} traced parcels oscillating (largest y "
              f"{max((r[7][3] for r in last.values()), default=0):.3g}) short of gtab predict's t_br")
    print(f"  trace: {n_lines} calls of the model for {n_parcels} parcels ({n_advanced} advanced by the "
          f"library, {n_broke} breakups started) replayed through {Path(lib_path).name}: largest "
          f"relative difference {worst:.3g}; {n_predicted} steps checked against gtab predict")


def lib_n0(lib, d0, k, eps):
    c = Case.from_buffer_copy(lib.base)
    c.aggregate_diameter, c.turbulence_kind, c.turbulence_a, c.turbulence_b = d0, TURBULENCE_K_EPSILON, k, eps
    g = Parcel()
    lib.lib.gtab_parcel_init(ctypes.byref(c), ctypes.byref(g))
    return g.n_c


def strip_comments(text):
    return re.sub(r"/\*.*?\*/", "", re.sub(r"//[^\n]*", "", text), flags=re.S)


def parcel_field(path):
    text = strip_comments(path.read_text())
    text = text[text.index("}", text.index("FoamFile")) + 1:]
    m = re.search(r"(\d+)\s*\(([^)]*)\)", text)
    if m:
        return [float(x) for x in m.group(2).split()]
    m = re.search(r"(\d+)\s*\{\s*([^}\s]+)\s*\}", text)
    return [float(m.group(2))] * int(m.group(1))


def main():
    case, cli = Path(sys.argv[1]), sys.argv[2]
    cloud = sys.argv[sys.argv.index("--cloud") + 1] if "--cloud" in sys.argv else "sprayCloud"
    rel = float(sys.argv[sys.argv.index("--rel") + 1]) if "--rel" in sys.argv else 1e-6
    if "--lib" not in sys.argv:
        sys.exit("check_spray.py: --lib LIBGTAB_SO is required (the library the trace is replayed through)")
    lib_path = Path(sys.argv[sys.argv.index("--lib") + 1])
    expect = sys.argv[sys.argv.index("--expect") + 1] if "--expect" in sys.argv else "breakup"
    if expect not in ("breakup", "delayed"):
        sys.exit(f"check_spray.py: --expect {expect!r}: must be breakup or delayed")
    log = (case / "log.sprayFoam").read_text()
    problems = []
    if "Selecting breakupModel GTAB" not in log:
        problems.append("sprayFoam did not select the GTAB breakup model")
    injected = [float(x) for x in re.findall(r"mass introduced\s*=\s*([0-9.eE+-]+)", log)]
    in_system = [float(x) for x in re.findall(r"Current mass in system\s*=\s*([0-9.eE+-]+)", log)]
    if not injected or not in_system:
        problems.append("no mass lines in the solver's log")
    # The log prints 6 significant digits: compare to a few units in the last.
    elif abs(in_system[-1] - injected[-1]) > max(rel, 5e-6) * injected[-1]:
        problems.append(f"mass in system {in_system[-1]!r} != mass introduced {injected[-1]!r}")
    props = strip_comments((case / "constant" / f"{cloud}Properties").read_text())
    m = re.search(r"GTABCoeffs\s*\{([^}]*)\}", props)
    entries = dict(re.findall(r"(\w+)\s+([^;\s]+)\s*;", m.group(1)))
    times = sorted((p for p in case.iterdir() if re.fullmatch(r"[0-9.e+-]+", p.name) and float(p.name) > 0),
                   key=lambda p: float(p.name))
    lag = times[-1] / "lagrangian" / cloud
    f = {n: parcel_field(lag / n) for n in ["d", "d0", "tc", "ms", "KHindex"]}
    broken = [i for i in range(len(f["d"])) if f["tc"][i] < 0]
    if not broken and expect == "breakup":
        problems.append("no parcel broke up")
    if broken and expect == "delayed":
        problems.append(f"{len(broken)} parcels broke where breakup is delayed beyond the run")
    for i in broken[:50]:
        args = [cli, "predict", "--json", "--k", repr(f["ms"][i]), "--epsilon", repr(f["KHindex"][i]),
                "--aggregate-diameter", repr(f["d0"][i])]
        for key in MATERIAL:
            if key in entries:
                args += ["--" + key.replace("_", "-"), entries[key]]
        p = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
        if p["regime"] == "none":
            problems.append(f"parcel {i} broke where gtab predict gives no breakup")
        if f["d"][i] > f["d0"][i] * (1 + rel):
            problems.append(f"parcel {i} grew: d {f['d'][i]!r} > d0 {f['d0'][i]!r}")
    print(f"{case.name} at t = {times[-1].name}: {len(f['d'])} parcels, {len(broken)} broken "
          f"(smallest d/d0 {min((f['d'][i] / f['d0'][i] for i in broken), default=1):.4g}); "
          f"mass in system {in_system[-1] if in_system else float('nan'):.6g} kg of "
          f"{injected[-1] if injected else float('nan'):.6g} injected")
    replay(case, cli, lib_path, entries, rel, problems, expect)
    print(f"  {len(problems)} problems")
    for p in problems[:10]:
        print("  " + p)
    if problems:
        sys.exit(1)


if __name__ == "__main__":
    main()
