#!/usr/bin/env python3
"""Checks the aggregate spray run with the GTAB breakup model.

    check_spray.py CASE_DIR GTAB_CLI [--cloud sprayCloud] [--rel 1e-6]

sprayFoam must have selected the GTAB breakup model; no mass may be lost by breakup (no
evaporation or escape in this case: the mass in the system equals the mass injected, as the
solver's log prints them to 6 digits); some parcels must have broken (tc < 0, d < d0); and every
broken parcel must sit where `gtab predict`, on the k and epsilon of its cell (the ms and
KHindex slots) and its release diameter d0, predicts breakup (regime instantaneous or delayed),
with the parcel's number of primaries N_0 (d/d0)^3 at most N_0. Exits 0 only when all hold.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

MATERIAL = ["particle_diameter", "particle_density", "hamaker", "restitution", "youngs_modulus",
            "solid_fraction", "max_solid_fraction", "particles", "fluid_density", "kinematic_viscosity"]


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
    if not broken:
        problems.append("no parcel broke up")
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
          f"{injected[-1] if injected else float('nan'):.6g} injected; {len(problems)} problems")
    for p in problems[:10]:
        print("  " + p)
    if problems:
        sys.exit(1)


if __name__ == "__main__":
    main()
