"""Reads the files of `gtab export` back with h5py and with VTK's own reader, and checks them.

Used by tests/export_output.rs. Modes:

  field DIR N DX NU     DIR/field.h5 and DIR/field.vti exported from a fluid field whose raw
                        arrays are DIR/{u,v,w,p,alpha}.f64 (little-endian float64, cell index
                        i + N (j + N k)): the datasets and cell data must equal them (velocity
                        averaged to the cell centres here, independently), with the attributes.
  checkpoint DIR NP     DIR/run.h5 exported from a coupled checkpoint: NP particles with their
                        positions, velocities and diameters, and the fluid datasets.
  modules               exits 0 when numpy, h5py and vtk import.
"""

import sys
from pathlib import Path

import numpy as np


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def raw(d, name, n):
    a = np.fromfile(Path(d) / f"{name}.f64", dtype="<f8")
    if a.size != n**3:
        fail(f"{name}.f64 has {a.size} values")
    # index i + n (j + n k): C order [k, j, i]; transposed to [i, j, k]
    return a.reshape((n, n, n)).transpose(2, 1, 0)


def close(a, b, what, tol=1e-13):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        fail(f"{what}: shape {a.shape}, expected {b.shape}")
    scale = max(1.0, float(np.abs(b).max()))
    err = float(np.abs(a - b).max())
    if err > tol * scale:
        fail(f"{what}: differs by {err:.3e}")


def field(d, n, dx, nu):
    import h5py
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader

    u, v, w, p, alpha = (raw(d, x, n) for x in ("u", "v", "w", "p", "alpha"))
    # lower-face values: the centre is the mean of face i and face i+1 (periodic)
    uc = np.stack(
        [
            0.5 * (u + np.roll(u, -1, axis=0)),
            0.5 * (v + np.roll(v, -1, axis=1)),
            0.5 * (w + np.roll(w, -1, axis=2)),
        ],
        axis=-1,
    )
    with h5py.File(Path(d) / "field.h5", "r") as f:
        for name in ("velocity", "pressure", "alpha", "vorticity_magnitude", "staggered/u"):
            if name not in f:
                fail(f"field.h5 has no dataset {name}: {list(f.keys())}")
        close(f["velocity"][...], uc, "velocity")
        close(f["pressure"][...], p, "pressure")
        close(f["alpha"][...], alpha, "alpha")
        close(f["staggered/u"][...], u, "staggered/u")
        close(f["staggered/v"][...], v, "staggered/v")
        units = {k: f[k].attrs["units"] for k in ("velocity", "pressure", "alpha")}
        units = {k: (x.decode() if isinstance(x, bytes) else x) for k, x in units.items()}
        if units != {"velocity": "m/s", "pressure": "Pa", "alpha": "1"}:
            fail(f"units {units}")
        a = f.attrs
        if int(a["grid_cells_per_side"]) != n:
            fail(f"grid_cells_per_side {a['grid_cells_per_side']}")
        close(a["grid_spacing"], dx, "grid_spacing")
        close(a["box_length"], n * dx, "box_length")
        close(a["kinematic_viscosity"], nu, "kinematic_viscosity")
        close(a["time"], 0.125, "time")
        for k in ("density", "epsilon", "re_lambda", "u_rms", "kolmogorov_length"):
            if not (float(a[k]) > 0):
                fail(f"attribute {k} = {a[k]}")
        # epsilon recomputed here: nu <grad u : grad u> of the face field (solenoidal: the
        # divergence term vanishes), by periodic differences of each component along each axis
        g = 0.0
        for comp in (u, v, w):
            for ax in range(3):
                g += np.mean(((np.roll(comp, -1, axis=ax) - comp) / dx) ** 2)
        close(a["epsilon"], nu * g, "epsilon", tol=1e-9)
        if a["epsilon_units"] not in ("m^2/s^3", b"m^2/s^3"):
            fail(f"epsilon_units {a['epsilon_units']}")
        if "particles" in f:
            fail("a field file has no particles")

    r = vtkXMLImageDataReader()
    r.SetFileName(str(Path(d) / "field.vti"))
    r.Update()
    img = r.GetOutput()
    if img.GetNumberOfCells() != n**3:
        fail(f"field.vti: {img.GetNumberOfCells()} cells, expected {n}^3")
    if abs(img.GetSpacing()[0] - dx) > 1e-12 * dx:
        fail(f"field.vti spacing {img.GetSpacing()}")
    cd = img.GetCellData()
    # VTK's cell order is x fastest: [k, j, i] in C order
    vu = vtk_to_numpy(cd.GetArray("u")).reshape((n, n, n, 3)).transpose(2, 1, 0, 3)
    close(vu, uc, "field.vti u")
    vp = vtk_to_numpy(cd.GetArray("p")).reshape((n, n, n)).transpose(2, 1, 0)
    close(vp, p, "field.vti p")
    print(f"OK field: {n}^3, h5 and vti equal to the inputs")


def checkpoint(d, np_):
    import h5py

    with h5py.File(Path(d) / "run.h5", "r") as f:
        if f.attrs["source"] not in ("gtab coupled checkpoint", b"gtab coupled checkpoint"):
            fail(f"source {f.attrs['source']}")
        pos = f["particles/position"][...]
        if pos.shape != (np_, 3):
            fail(f"particles/position shape {pos.shape}")
        dia = f["particles/diameter"][...]
        if dia.shape != (np_,) or not np.all(dia > 0):
            fail(f"diameters {dia[:3]}")
        if f["particles/diameter"].attrs["units"] not in ("m", b"m"):
            fail("particles/diameter units")
        if f["particles/velocity"].shape != (np_, 3):
            fail("particles/velocity shape")
        n = int(f.attrs["grid_cells_per_side"])
        if f["velocity"].shape != (n, n, n, 3):
            fail(f"velocity shape {f['velocity'].shape}")
        if not np.all((f["alpha"][...] > 0) & (f["alpha"][...] <= 1)):
            fail("alpha out of (0, 1]")
        if not float(f.attrs["tau_f0"]) > 0:
            fail("tau_f0")
    print(f"OK checkpoint: {np_} particles")


def main():
    mode = sys.argv[1]
    if mode == "modules":
        import h5py  # noqa: F401
        import vtkmodules.vtkIOXML  # noqa: F401

        return
    if mode == "field":
        field(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]))
    elif mode == "checkpoint":
        checkpoint(sys.argv[2], int(sys.argv[3]))
    else:
        fail(f"unknown mode {mode}")


if __name__ == "__main__":
    main()
