#!/usr/bin/env python3
"""Compares what gtabFields wrote in an OpenFOAM case with `gtab predict` on the same inputs.

    compare_fields.py CASE_DIR GTAB_CLI [--rel 1e-6]

Reads the latest time's k, epsilon, t_br, breakupRate, regime and Ad_eta (cells and boundary
faces, ASCII), the material and GTABCoeffs of system/gtabFieldsDict, runs
`gtab predict --cells` on every cell and face and `gtab predict --json` on one cell of each
regime, and exits 0 only when every value agrees to the relative tolerance.
"""

import csv
import json
import math
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REGIMES = {"instantaneous": 0, "delayed": 1, "none": 2}
MATERIAL = [
    "particle_diameter", "particle_density", "hamaker", "restitution", "youngs_modulus",
    "aggregate_diameter", "solid_fraction", "max_solid_fraction", "particles",
    "fluid_density", "kinematic_viscosity",
]
COEFFICIENTS = ["c_f", "c_k", "c_d", "c_b", "c_theta", "rate_constant", "ad_eta_crit", "ad_eta_instant"]


def strip_comments(text):
    return re.sub(r"/\*.*?\*/", "", re.sub(r"//[^\n]*", "", text), flags=re.S)


def scalar_list(text):
    """`uniform v` or `nonuniform List<scalar> N (v ...)` at the start of text: (values|v, N)."""
    text = text.lstrip()
    m = re.match(r"uniform\s+([^;\s]+)", text)
    if m:
        return float(m.group(1)), None
    m = re.match(r"nonuniform\s+List<scalar>\s*(\d+)\s*\(([^)]*)\)", text)
    if not m:
        raise ValueError(f"unreadable field entry: {text[:80]!r}")
    values = [float(x) for x in m.group(2).split()]
    if len(values) != int(m.group(1)):
        raise ValueError("list length mismatch")
    return values, int(m.group(1))


def face_counts(case):
    text = strip_comments((case / "constant/polyMesh/boundary").read_text())
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"(\w+)\s*\{[^}]*?nFaces\s+(\d+);", text)}


def read_field(path, n_cells, faces):
    """The cells' values and, per patch that has a `value`, the faces' values."""
    text = strip_comments(path.read_text())
    i = text.index("internalField") + len("internalField")
    v, _ = scalar_list(text[i:])
    cells = v if isinstance(v, list) else [v] * n_cells
    patches = {}
    b = text[text.index("boundaryField"):]
    for m in re.finditer(r"(\w+)\s*\{([^{}]*)\}", b):
        name, body = m.group(1), m.group(2)
        j = body.find("value")
        if j < 0 or name not in faces:
            continue
        v, _ = scalar_list(body[j + len("value"):])
        patches[name] = v if isinstance(v, list) else [v] * faces[name]
    return cells, patches


def dict_entries(path):
    text = strip_comments(path.read_text())
    coeffs = {}
    m = re.search(r"GTABCoeffs\s*\{([^}]*)\}", text)
    if m:
        coeffs = dict(re.findall(r"(\w+)\s+([^;\s]+)\s*;", m.group(1)))
        text = text[: m.start()] + text[m.end():]
    return dict(re.findall(r"^\s*(\w+)\s+([^;\n]+?)\s*;", text, flags=re.M)), coeffs


def close(a, b, rel):
    if a == b:
        return True
    if math.isinf(a) or math.isinf(b):
        return False
    return abs(a - b) <= rel * max(abs(a), abs(b))


def main():
    case, cli = Path(sys.argv[1]), sys.argv[2]
    rel = float(sys.argv[sys.argv.index("--rel") + 1]) if "--rel" in sys.argv else 1e-6
    times = sorted((p for p in case.iterdir() if re.fullmatch(r"[0-9.e+-]+", p.name) and float(p.name) > 0),
                   key=lambda p: float(p.name))
    if not times:
        sys.exit(f"{case}: no time directory written")
    t = times[-1]
    entries, coeffs = dict_entries(case / "system/gtabFieldsDict")
    no_breakup = float(entries.get("noBreakupTime", "1e30"))
    faces = face_counts(case)
    k_cells, _ = read_field(t / "k", 0, faces)
    n = len(k_cells)
    fields = {name: read_field(t / name, n, faces) for name in ["k", "epsilon", "t_br", "breakupRate", "regime", "Ad_eta"]}
    # Rows: every cell, then every face of the patches that carry values in all fields.
    rows = [("cell%d" % i, i, None) for i in range(n)]
    for patch in faces:
        if all(patch in fields[f][1] for f in fields):
            rows += [("%s%d" % (patch, j), j, patch) for j in range(faces[patch])]

    def value(name, row):
        _, i, patch = row
        cells, patches = fields[name]
        return cells[i] if patch is None else patches[patch][i]

    inside = [r for r in rows if value("regime", r) >= 0]
    flags = []
    for key in MATERIAL:
        if key in entries:
            flags += ["--" + key.replace("_", "-"), entries[key]]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        coef = tmp / "coefficients.toml"
        coef.write_text("".join(f"{k} = {float(v)!r}\n" for k, v in coeffs.items() if k in COEFFICIENTS))
        cells_csv, out_csv = tmp / "cells.csv", tmp / "out.csv"
        with cells_csv.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["id", "k", "epsilon"])
            for r in inside:
                w.writerow([r[0], repr(value("k", r)), repr(value("epsilon", r))])
        subprocess.run([cli, "predict", "--cells", str(cells_csv), "--output", str(out_csv),
                        "--coefficients", str(coef), *flags], check=True, capture_output=True)
        with out_csv.open() as f:
            # the CLI copies the ids under the input's own column name ("id")
            cli_rows = {row["id"]: row for row in csv.DictReader(f)}
        bad = []
        counts = {0: 0, 1: 0, 2: 0}
        one_per_regime = {}
        for r in inside:
            c = cli_rows[r[0]]
            regime = REGIMES[c["regime"]]
            counts[regime] += 1
            one_per_regime.setdefault(regime, r)
            t_br = float(c["t_br"])
            checks = [
                ("regime", value("regime", r), float(regime)),
                ("t_br", value("t_br", r), no_breakup if math.isinf(t_br) else t_br),
                ("breakupRate", value("breakupRate", r), float(c["breakup_rate"])),
                ("Ad_eta", value("Ad_eta", r), float(c["ad_eta"])),
            ]
            bad += [(r[0], name, got, want) for name, got, want in checks if not close(got, want, rel)]
        # The single-case path of the CLI on one cell of each regime.
        for regime, r in sorted(one_per_regime.items()):
            out = subprocess.run([cli, "predict", "--json", "--coefficients", str(coef), *flags,
                                  "--k", repr(value("k", r)), "--epsilon", repr(value("epsilon", r))],
                                 check=True, capture_output=True, text=True)
            p = json.loads(out.stdout)
            t_br = no_breakup if p["t_br"] is None else p["t_br"]
            for name, got, want in [("regime", value("regime", r), float(REGIMES[p["regime"]])),
                                    ("t_br", value("t_br", r), t_br),
                                    ("breakupRate", value("breakupRate", r), p["breakup_rate"]),
                                    ("Ad_eta", value("Ad_eta", r), p["ad_eta"])]:
                if not close(got, want, rel):
                    bad.append((r[0] + " (--json)", name, got, want))
    outside = len(rows) - len(inside)
    print(f"{case.name} at t = {t.name}: {len(inside)} cells and faces compared with gtab predict "
          f"({counts[0]} instantaneous, {counts[1]} delayed, {counts[2]} none; {outside} outside the "
          f"model's range), {len(bad)} differ by more than {rel:g} relative")
    for b in bad[:10]:
        print("  %s %s: OpenFOAM %r, gtab predict %r" % b)
    if bad or not inside:
        sys.exit(1)


if __name__ == "__main__":
    main()
