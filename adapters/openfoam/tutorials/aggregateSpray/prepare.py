#!/usr/bin/env python3
"""Turns a copy of OpenFOAM's sprayFoam tutorial aachenBomb into a small aggregate spray.

    prepare.py CASE_DIR [--hamaker A]

With the default hamaker (1e-21 J) breakup is instantaneous in the carrier's turbulence (k about
1 m^2/s^2, epsilon 90 to 160 m^2/s^3) and the parcels fragment at once; with --hamaker 3e-20
the same turbulence gives delayed breakup (t_br about 2 ms, beyond the run), so the parcels'
oscillators advance over the steps without breaking.

A coarse mesh, 20 steps, no chemistry, combustion, evaporation or heat transfer (the parcels
are aggregates: their diameter changes only by breakup), and the GTAB breakup model with the
GTABCarrier cloud function. Every edit must find its line, so a changed tutorial fails loudly.
"""

import gzip
import re
import sys
from pathlib import Path

case = Path(sys.argv[1])
hamaker = sys.argv[sys.argv.index("--hamaker") + 1] if "--hamaker" in sys.argv else "1e-21"
float(hamaker)  # a number, or fail here

GTAB = """breakupModel    GTAB;

    GTABCoeffs
    {
        particle_diameter   1e-6;      // primaries of 1 um in the injected aggregates
        particle_density    2650;
        hamaker             HAMAKER;
        solid_fraction      0.6;
        fluid_density       21.8;      // air at 5 MPa, 800 K
        kinematic_viscosity 1.6e-06;
        traceParcels        20;        // the calls for the first 20 parcels, for check_spray.py
    }
"""


def edit(path, pattern, repl, count=1):
    text = path.read_text()
    new, n = re.subn(pattern, repl, text, count=count, flags=re.M)
    if n == 0:
        sys.exit(f"{path}: no match for {pattern!r}")
    path.write_text(new)


gz = case / "constant/sprayCloudProperties.gz"
if gz.exists():
    (case / "constant/sprayCloudProperties").write_bytes(gzip.decompress(gz.read_bytes()))
    gz.unlink()
spray = case / "constant/sprayCloudProperties"
edit(case / "system/blockMeshDict", r"\(41 41 100\)", "(8 8 20)")
edit(case / "system/controlDict", r"^endTime\s+[^;]+;", "endTime         5e-05;")
edit(case / "system/controlDict", r"^writeInterval\s+[^;]+;", "writeInterval   5e-05;")
edit(case / "system/controlDict", r"^writeFormat\s+[^;]+;", "writeFormat     ascii;")
edit(case / "system/controlDict", r"^writePrecision\s+[^;]+;", "writePrecision  17;\n\nlibs            (\"libgtabLagrangian.so\");")
edit(case / "constant/chemistryProperties", r"^chemistry\s+on;", "chemistry       off;")
edit(case / "constant/combustionProperties", r"^combustionModel\s+\w+;", "combustionModel none;")
edit(spray, r"breakupModel\s+\w+;.*$", GTAB.replace("HAMAKER", hamaker))
edit(spray, r"minValue\s+1e-06;", "minValue        1e-05;")  # aggregates of 10 primaries or more
edit(spray, r"phaseChangeModel\s+\w+;", "phaseChangeModel none;")
edit(spray, r"heatTransferModel\s+\w+;", "heatTransferModel none;")
edit(spray, r"^cloudFunctions\s*\n\{", "cloudFunctions\n{\n    gtabCarrier1\n    {\n        type    GTABCarrier;\n    }\n")
