"""Reads gtab's VTK XML output back with VTK's own readers and with meshio, and checks it.

Used by tests/vtk_output.rs. Modes:

  values DIR N DX       DIR/fields.vti and DIR/particles.vtu written from the raw inputs in
                        DIR/*.f64 (little-endian float64): the cell data must equal the inputs
                        averaged to the cell centres here, independently, with numpy.
  run DIR N NP          a run's folder: DIR/run.pvd lists every frame with its time; each .vti
                        is the N^3-cell periodic box, each .vtu holds NP vertices.
  modules               exits 0 when numpy, meshio and vtk import.
"""

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def vtk_image(path):
    # only the XML readers: no rendering, no OpenGL library needed
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader

    r = vtkXMLImageDataReader()
    r.SetFileName(str(path))
    r.Update()
    img = r.GetOutput()
    if img is None or img.GetNumberOfCells() == 0:
        fail(f"{path}: VTK read no cells")
    cd = img.GetCellData()
    arrays = {cd.GetArrayName(i): vtk_to_numpy(cd.GetArray(i)) for i in range(cd.GetNumberOfArrays())}
    fd = img.GetFieldData()
    tv = fd.GetArray("TimeValue")
    time = None if tv is None else tv.GetValue(0)
    return img, arrays, time


def vtk_vertices(path):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    g = r.GetOutput()
    pd = g.GetPointData()
    arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
    pts = vtk_to_numpy(g.GetPoints().GetData()) if g.GetNumberOfPoints() else np.zeros((0, 3))
    return g, pts, arrays


def check_box(img, n, dx, path):
    if img.GetNumberOfCells() != n**3:
        fail(f"{path}: {img.GetNumberOfCells()} cells, expected {n}^3")
    if tuple(img.GetDimensions()) != (n + 1, n + 1, n + 1):
        fail(f"{path}: dimensions {img.GetDimensions()}, expected {n + 1} points per axis")
    if tuple(img.GetOrigin()) != (0.0, 0.0, 0.0):
        fail(f"{path}: origin {img.GetOrigin()}")
    if dx is not None and not np.allclose(img.GetSpacing(), [dx] * 3, rtol=1e-15, atol=0):
        fail(f"{path}: spacing {img.GetSpacing()}, expected {dx}")
    b = img.GetBounds()
    if dx is not None and not np.allclose(b, [0, n * dx] * 3, rtol=1e-14, atol=0):
        fail(f"{path}: bounds {b}, expected the box [0, {n * dx}]^3")


def grid(dirp, name, n):
    # x fastest: index i + n (j + n k) -> array [k, j, i]
    return np.fromfile(dirp / f"{name}.f64", dtype="<f8").reshape(n, n, n)


def mode_values(dirp, n, dx):
    import meshio

    u, v, w = (grid(dirp, c, n) for c in ("u", "v", "w"))
    p, alpha = grid(dirp, "p", n), grid(dirp, "alpha", n)
    fx, fy, fz = (grid(dirp, c, n) for c in ("fx", "fy", "fz"))
    img, a, time = vtk_image(dirp / "fields.vti")
    check_box(img, n, dx, "fields.vti")
    if time != 0.125:
        fail(f"fields.vti: TimeValue {time}, expected 0.125")

    def centre(f, axis):
        # axis in array order: x = 2, y = 1, z = 0
        return 0.5 * (f + np.roll(f, -1, axis=axis))

    want_u = np.stack([centre(u, 2), centre(v, 1), centre(w, 0)], axis=-1).reshape(-1, 3)
    want_f = np.stack([centre(fx, 2), centre(fy, 1), centre(fz, 0)], axis=-1).reshape(-1, 3)
    # vorticity on the edges, averaged to the centre (the MAC layout of src/dns/fluid/grid.rs)
    d = lambda f, ax: (f - np.roll(f, 1, axis=ax)) / dx  # backward difference
    ox = d(w, 1) - d(v, 0)  # x-edges (i+1/2, j, k)
    oy = d(u, 0) - d(w, 2)  # y-edges (i, j+1/2, k)
    oz = d(v, 2) - d(u, 1)  # z-edges (i, j, k+1/2)
    avg = lambda f, a1, a2: 0.25 * (f + np.roll(f, -1, a1) + np.roll(f, -1, a2) + np.roll(np.roll(f, -1, a1), -1, a2))
    om = np.sqrt(avg(ox, 1, 0) ** 2 + avg(oy, 2, 0) ** 2 + avg(oz, 2, 1) ** 2).reshape(-1)
    for name, want, exact in (
        ("u", want_u, True),
        ("p", p.reshape(-1), True),
        ("alpha", alpha.reshape(-1), True),
        ("F_inter", want_f, True),
        ("vorticity_magnitude", om, False),
    ):
        if name not in a:
            fail(f"fields.vti: no cell array {name} (has {sorted(a)})")
        got = a[name]
        if got.shape != want.shape:
            fail(f"fields.vti {name}: shape {got.shape}, expected {want.shape}")
        if exact:
            if not np.array_equal(got, want):
                fail(f"fields.vti {name}: max |diff| {np.abs(got - want).max()}")
        elif not np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max()):
            fail(f"fields.vti {name}: max |diff| {np.abs(got - want).max()} of {np.abs(want).max()}")
    if om.max() <= 0:
        fail("the test field has no vorticity")

    pos = np.fromfile(dirp / "pos.f64", dtype="<f8").reshape(-1, 3)
    vel = np.fromfile(dirp / "vel.f64", dtype="<f8").reshape(-1, 3)
    omega = np.fromfile(dirp / "omega.f64", dtype="<f8").reshape(-1, 3)
    force = np.fromfile(dirp / "force.f64", dtype="<f8").reshape(-1, 3)
    ints = np.fromfile(dirp / "ints.i32", dtype="<i4").reshape(3, -1)
    g, pts, pa = vtk_vertices(dirp / "particles.vtu")
    if g.GetNumberOfCells() != len(pos) or not np.array_equal(pts, pos):
        fail("particles.vtu (VTK): points differ")
    m = meshio.read(dirp / "particles.vtu")
    if not np.array_equal(m.points, pos):
        fail("particles.vtu (meshio): points differ")
    if [c.type for c in m.cells] != ["vertex"] or len(m.cells[0].data) != len(pos):
        fail(f"particles.vtu (meshio): cells {m.cells}")
    for name, want in (
        ("velocity", vel),
        ("omega", omega),
        ("fluid_force", force),
        ("cluster_id", ints[0]),
        ("coordination_number", ints[1]),
        ("in_aggregate", ints[2]),
    ):
        for who, arrays in (("VTK", pa), ("meshio", m.point_data)):
            if name not in arrays:
                fail(f"particles.vtu ({who}): no point array {name}")
            if not np.array_equal(np.asarray(arrays[name]).reshape(want.shape), want):
                fail(f"particles.vtu ({who}) {name}: {arrays[name]} vs {want}")
    print("values: ok")


def mode_run(dirp, n, np_, rho):
    import meshio

    pvd = ET.parse(dirp / "run.pvd").getroot()
    if pvd.get("type") != "Collection":
        fail("run.pvd is not a Collection")
    sets = pvd.find("Collection").findall("DataSet")
    parts = {}
    for s in sets:
        parts.setdefault(s.get("part"), []).append((float(s.get("timestep")), s.get("file")))
    if sorted(parts) != ["0", "1"]:
        fail(f"run.pvd parts {sorted(parts)}")
    fields, particles = parts["0"], parts["1"]
    times = [t for t, _ in fields]
    if len(times) < 2 or times != sorted(times) or len(set(times)) != len(times):
        fail(f"run.pvd: times {times} must increase, at least two frames")
    if times[0] != 0.0:
        fail(f"run.pvd: the first frame is at release (t = 0), got {times[0]}")
    if [t for t, _ in particles] != times:
        fail("run.pvd: particle and field frames at different times")
    for (t, f), (_, q) in zip(fields, particles):
        img, arrays, tv = vtk_image(dirp / f)
        check_box(img, n, None, f)
        if tv != t:
            fail(f"{f}: TimeValue {tv} vs run.pvd {t}")
        for name in ("u", "p", "alpha", "vorticity_magnitude", "F_inter"):
            if name not in arrays or len(arrays[name]) != n**3:
                fail(f"{f}: cell array {name} missing or not {n}^3 long")
            if not np.all(np.isfinite(arrays[name])):
                fail(f"{f}: {name} not finite")
        if not (arrays["alpha"].min() < 1.0 <= arrays["alpha"].max() + 1e-12):
            fail(f"{f}: alpha shows no particles")
        m = meshio.read(dirp / q)
        if len(m.points) != np_:
            fail(f"{q}: {len(m.points)} points, expected {np_}")
        if float(m.field_data["TimeValue"][0]) != t:
            fail(f"{q}: TimeValue {m.field_data['TimeValue']} vs run.pvd {t}")
        for name in ("velocity", "omega", "cluster_id", "coordination_number", "in_aggregate", "diameter", "fluid_force"):
            if name not in m.point_data:
                fail(f"{q}: no point array {name}")
        force = np.asarray(m.point_data["fluid_force"]).reshape(-1, 3)
        if not np.all(np.isfinite(force)):
            fail(f"{q}: fluid_force not finite")
        # the particles' force is what the fluid receives back: sum f = -rho dx^3 sum F_inter
        if t > 0.0:
            dx = img.GetSpacing()[0]
            back = -rho * dx**3 * np.asarray(arrays["F_inter"]).reshape(-1, 3).sum(axis=0)
            scale = np.abs(force).sum()
            if scale <= 0.0 or np.abs(force.sum(axis=0) - back).max() > 1e-9 * scale:
                fail(f"{q}: sum of fluid_force {force.sum(axis=0)} vs -rho dx^3 sum F_inter {back} (scale {scale})")
    print(f"run: ok ({len(times)} frames, t = {times})")


if __name__ == "__main__":
    if sys.argv[1] == "modules":
        import meshio  # noqa: F401
        import vtkmodules.vtkIOXML  # noqa: F401

        sys.exit(0)
    d = Path(sys.argv[2])
    if sys.argv[1] == "values":
        mode_values(d, int(sys.argv[3]), float(sys.argv[4]))
    elif sys.argv[1] == "run":
        mode_run(d, int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]))
    else:
        fail(f"unknown mode {sys.argv[1]}")
