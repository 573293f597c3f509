#!/usr/bin/env python3
"""Compares the G-TAB state of a cloud's parcels with `gtab predict` on the same inputs.

    compare_parcels.py CASE_DIR GTAB_CLI [--cloud kinematicCloud] [--rel 1e-6] [--restart-of CASE]

For a case whose carrier turbulence is uniform (0/k, 0/epsilon), reads the latest time's
parcel fields written by GTABCloud (gtab_breakupAge, gtab_age, gtab_nc, gtab_D0, d, nParticle)
and the GTABCloud entry of constant/<cloud>Properties, and checks for every parcel: it broke at
`gtab predict`'s t_br; N_c = max(1, N_0 - rate (age - t_br)) with the predicted rate; the
breakup rule: d = D0 (N_c/N_0)^(1/3) with the mass nParticle d^3 of the release kept; and the
G-TAB age equals the parcel's own age (all parcels are injected at the start). Exits 0
only when all agree to the relative tolerance. With --restart-of CASE (a run from the start that
CASE_DIR continued from one of its written times) the parcels' fields at the latest time must also
equal CASE's: the state survives the restart.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

MATERIAL = [
    "particle_diameter", "particle_density", "hamaker", "restitution", "youngs_modulus",
    "solid_fraction", "max_solid_fraction", "particles", "fluid_density", "kinematic_viscosity",
]
COEFFICIENTS = ["c_f", "c_k", "c_d", "c_b", "c_theta", "rate_constant", "ad_eta_crit", "ad_eta_instant"]


def strip_comments(text):
    return re.sub(r"/\*.*?\*/", "", re.sub(r"//[^\n]*", "", text), flags=re.S)


def block_with(text, marker):
    """The innermost {...} block containing marker."""
    i = text.index(marker)
    depth, start = 0, i
    while start > 0:
        start -= 1
        if text[start] == "}":
            depth += 1
        elif text[start] == "{":
            if depth == 0:
                break
            depth -= 1
    depth, end = 0, i
    while end < len(text):
        if text[end] == "{":
            depth += 1
        elif text[end] == "}":
            if depth == 0:
                break
            depth -= 1
        end += 1
    return text[start + 1:end]


def uniform(path):
    m = re.search(r"internalField\s+uniform\s+([^;\s]+)", strip_comments(path.read_text()))
    if not m:
        sys.exit(f"{path}: the parcel check needs a uniform internalField")
    return float(m.group(1))


def parcel_field(path):
    text = strip_comments(path.read_text())
    text = text[text.index("}", text.index("FoamFile")) + 1:]
    m = re.search(r"(\d+)\s*\(([^)]*)\)", text)
    if m:
        return [float(x) for x in m.group(2).split()]
    m = re.search(r"(\d+)\s*\{\s*([^}\s]+)\s*\}", text)  # n{value}
    return [float(m.group(2))] * int(m.group(1))


def close(a, b, rel):
    return a == b or abs(a - b) <= rel * max(abs(a), abs(b))


def main():
    case, cli = Path(sys.argv[1]), sys.argv[2]
    cloud = sys.argv[sys.argv.index("--cloud") + 1] if "--cloud" in sys.argv else "kinematicCloud"
    rel = float(sys.argv[sys.argv.index("--rel") + 1]) if "--rel" in sys.argv else 1e-6
    props = strip_comments((case / "constant" / f"{cloud}Properties").read_text())
    entry = block_with(props, "GTABCloud;")
    coeffs = {}
    m = re.search(r"GTABCoeffs\s*\{([^}]*)\}", entry)
    if m:
        coeffs = dict(re.findall(r"(\w+)\s+([^;\s]+)\s*;", m.group(1)))
        entry = entry[: m.start()] + entry[m.end():]
    entries = dict(re.findall(r"(\w+)\s+([^;{}\s]+)\s*;", entry))
    k, eps = uniform(case / "0" / entries.get("k", "k")), uniform(case / "0" / entries.get("epsilon", "epsilon"))
    times = sorted((p for p in case.iterdir() if re.fullmatch(r"[0-9.e+-]+", p.name) and float(p.name) > 0),
                   key=lambda p: float(p.name))
    lag = times[-1] / "lagrangian" / cloud
    f = {n: parcel_field(lag / n) for n in ["gtab_breakupAge", "gtab_age", "gtab_nc", "gtab_D0", "d", "nParticle", "age"]}
    n = len(f["d"])
    coef_path = case / "gtab-coefficients.toml"
    coef_path.write_text("".join(f"{key} = {float(v)!r}\n" for key, v in coeffs.items() if key in COEFFICIENTS))
    bad = []
    for i in range(n):
        d0 = f["gtab_D0"][i]
        args = [cli, "predict", "--json", "--coefficients", str(coef_path), "--k", repr(k), "--epsilon", repr(eps),
                "--aggregate-diameter", repr(d0)]
        for key in MATERIAL:
            if key in entries:
                args += ["--" + key.replace("_", "-"), entries[key]]
        if "particles" not in entries:
            # GTABCloud leaves N_0 to the library, phi (D0/d_p)^3; the CLI's default is the
            # paper's N_p, so it is given explicitly.
            phi = float(entries.get("solid_fraction", "0.6"))
            n0 = max(1.0, phi * (d0 / float(entries["particle_diameter"])) ** 3)
            args += ["--particles", repr(n0)]
        p = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
        if p["t_br"] is None:
            sys.exit("the case must break up: choose the material so that gtab predict gives a t_br")
        n0 = p["particles"]
        age, t_br = f["gtab_age"][i], p["t_br"]
        n_c = max(1.0, n0 - p["breakup_rate"] * (age - t_br)) if age >= t_br else n0
        d = d0 * (n_c / n0) ** (1 / 3) if n_c > 1 else float(entries["particle_diameter"])
        for name, got, want in [
            ("breakup age", f["gtab_breakupAge"][i], t_br),
            ("N_c", f["gtab_nc"][i], n_c),
            ("d", f["d"][i], d),
            ("mass nParticle d^3", f["nParticle"][i] * f["d"][i] ** 3, d0**3),
            ("G-TAB age against the parcel's age", f["gtab_age"][i], f["age"][i]),
        ]:
            if not close(got, want, rel):
                bad.append((i, name, got, want))
    print(f"{case.name} at t = {times[-1].name}: {n} parcels compared with gtab predict "
          f"(t_br = {t_br:.6g} s), {len(bad)} values differ by more than {rel:g} relative")
    if "--restart-of" in sys.argv:
        other = Path(sys.argv[sys.argv.index("--restart-of") + 1]) / times[-1].name / "lagrangian" / cloud
        for name in ["gtab_y", "gtab_dydt", "gtab_age", "gtab_nc", "gtab_breakupAge", "d", "nParticle"]:
            a, b = parcel_field(lag / name), parcel_field(other / name)
            if len(a) != len(b) or not all(close(x, y, 1e-12) for x, y in zip(a, b)):
                bad.append((-1, f"{name} after restart", a[:3], b[:3]))
        print(f"  restarted from {sys.argv[sys.argv.index('--restart-of') + 1]}: the parcels' state "
              f"{'differs' if bad else 'equals the uninterrupted run'}")
    for b in bad[:10]:
        print("  parcel %d %s: OpenFOAM %r, expected %r" % b)
    if bad or n == 0:
        sys.exit(1)


if __name__ == "__main__":
    main()
