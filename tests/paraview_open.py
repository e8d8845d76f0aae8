#!/usr/bin/python3
"""ParaView itself opens a run's trajectory through its XDMF sidecar (docs/trajectories.md), run by
ctest as Viewer.ParaViewOpensTheTrajectory:

  paraview_open.py JAMDEM [--png PICTURE]     (with /usr/bin/python3, which has h5py)

runs JAMDEM on a small compaction that writes an H5MD trajectory and its sidecar, then ParaView's
`pvbatch` on this same file in its reader mode:

  pvbatch --force-offscreen-rendering paraview_open.py --read FILE.h5.xdmf OUT.npz

which opens the sidecar with the legacy "XDMF Reader" (XDMFReader, Xdmf2: ParaView 5.11's Xdmf3
readers cannot read hyperslabs), goes to the last time step and saves what ParaView holds in
OUT.npz: its time steps, the particle block's points and point arrays, the contact block's
cells (point ids) and cell arrays. Back in /usr/bin/python3 these are compared with the H5MD
file read by h5py (two processes, so two HDF5 libraries never share one): as many time steps
as frames, at the frames' times; the points equal to /particles/all/position/value[-1] bit for
bit; the point arrays diameter, vx, vy, fx, fy, omega, rattler (and id) equal to the file's;
one two-point line a disk-disk contact of the last frame, from the point of disk i to that of
disk j, with fn, ft, ut, sliding equal to the file's. Prints "paraview ok: ..." and exits 0,
names each failure and exits 1, exits 77 (ctest: skipped) when pvbatch is not installed.

With --png, also a picture of the last frame (disks coloured by diameter, contact lines by fn),
which the render mode draws from any sidecar:

  pvbatch --force-offscreen-rendering paraview_open.py --render FILE.h5.xdmf PICTURE.png

(Debian's ParaView renders through GLX even offscreen: without $DISPLAY, under xvfb-run.)
"""
import os
import shutil
import subprocess
import sys
import tempfile

# 150 disks compacted to phi 0.8 (wall contacts and disk pairs), a frame every 150 steps and at
# every measured packing: frames at distinct times (no jump frames, which may share a step).
SCENE = """[particles]
count = 150
seed = 4
[protocol]
kind = "compact"
strain_rate = 1e-2
phi_target = 0.8
max_relax_steps = 600
[output]
trajectory = "t.h5"
snapshot_every = 150
snapshot_measured = true
"""

POINT_ARRAYS = ("diameter", "vx", "vy", "fx", "fy", "omega", "rattler")
CELL_ARRAYS = ("fn", "ft", "ut", "sliding")


# ---- in pvbatch ----

def read_with_paraview(xdmf, out):
    import numpy as np
    from paraview import servermanager
    from paraview import simple as pv
    from vtkmodules.util.numpy_support import vtk_to_numpy

    reader = pv.XDMFReader(registrationName="trajectory", FileNames=[os.path.abspath(xdmf)])
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    last = times[-1] if times else 0.0
    reader.UpdatePipeline(last)
    data = servermanager.Fetch(reader)
    saved = {"times": np.array(times, dtype=float), "blocks": np.array([])}
    names = []
    it = data.NewIterator()
    it.UnRegister(None)
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        block = it.GetCurrentDataObject()
        name = it.GetCurrentMetaData().Get(data.NAME())
        names.append(name)
        saved[name + ".points"] = vtk_to_numpy(block.GetPoints().GetData())
        saved[name + ".cell_sizes"] = np.array([block.GetCell(c).GetNumberOfPoints()
                                                for c in range(block.GetNumberOfCells())], dtype=np.int64)
        saved[name + ".cell_points"] = np.array([block.GetCell(c).GetPointId(p)
                                                 for c in range(block.GetNumberOfCells())
                                                 for p in range(block.GetCell(c).GetNumberOfPoints())], dtype=np.int64)
        for kind, fields in (("point", block.GetPointData()), ("cell", block.GetCellData())):
            for a in range(fields.GetNumberOfArrays()):
                arr = fields.GetArray(a)
                saved[f"{name}.{kind}.{arr.GetName()}"] = vtk_to_numpy(arr)
        it.GoToNextItem()
    saved["blocks"] = np.array(names)
    np.savez(out, **saved)


def render(xdmf, png):
    """The last frame: disks of their diameter coloured by it, contact lines coloured by fn."""
    from paraview import simple as pv

    reader = pv.XDMFReader(registrationName="trajectory", FileNames=[os.path.abspath(xdmf)])
    reader.UpdatePipelineInformation()
    time = reader.TimestepValues[-1]
    view = pv.CreateView("RenderView")
    view.ViewSize = [1000, 1000]
    view.ViewTime = time
    view.OrientationAxesVisibility = 0
    view.Background = [1, 1, 1]
    view.UseColorPaletteForBackground = 0
    disks = pv.ExtractBlock(registrationName="particles", Input=reader, Selectors=["/Root/particles"])
    lines = pv.ExtractBlock(registrationName="contacts", Input=reader, Selectors=["/Root/contacts"])
    d = pv.Show(disks, view)
    d.SetRepresentationType("Point Gaussian")
    d.ShaderPreset = "Plain circle"
    d.ScaleByArray = 1
    d.SetScaleArray = ["POINTS", "diameter"]
    d.UseScaleFunction = 0  # the splat's radius: GaussianRadius x diameter
    d.GaussianRadius = 0.5
    pv.ColorBy(d, ("POINTS", "diameter"))
    dl = pv.GetColorTransferFunction("diameter")
    lo, hi = disks.PointData["diameter"].GetRange()
    dl.RGBPoints = [lo, 0.80, 0.85, 0.92, hi, 0.58, 0.64, 0.75]  # two pale shades under the lines
    c = pv.Show(lines, view)
    c.SetRepresentationType("Surface")
    c.LineWidth = 2
    c.RenderLinesAsTubes = 1
    pv.ColorBy(c, ("CELLS", "fn"))
    fl = pv.GetColorTransferFunction("fn")
    fl.ApplyPreset("Inferno (matplotlib)", True)
    fl.RescaleTransferFunction(*lines.CellData["fn"].GetRange())
    bar = pv.GetScalarBar(fl, view)
    bar.Title = "fn (k_n d)"
    bar.ComponentTitle = ""
    bar.TitleColor = bar.LabelColor = [0, 0, 0]
    c.SetScalarBarVisibility(view, True)
    dbar = pv.GetScalarBar(dl, view)
    dbar.Title = "diameter (d)"
    dbar.ComponentTitle = ""
    dbar.TitleColor = dbar.LabelColor = [0, 0, 0]
    dbar.WindowLocation = "Upper Left Corner"
    d.SetScalarBarVisibility(view, True)
    view.InteractionMode = "2D"
    pv.ResetCamera(view)
    pv.SaveScreenshot(png, view, ImageResolution=[1000, 1000])
    pv.Delete(view)  # before the interpreter's exit tears its window down (else GLXBadContext)


# ---- in /usr/bin/python3 ----

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


def same(got, want, what):
    import numpy as np
    return check(got is not None and np.shape(got) == np.shape(want) and np.array_equal(got, want),
                 f"{what}: ParaView {None if got is None else np.shape(got)}, file {np.shape(want)}")


def compare(npz, traj):
    import h5py
    import numpy as np
    pv = np.load(npz)
    blocks = [str(b) for b in pv["blocks"]]
    get = lambda key: pv[key] if key in pv.files else None
    with h5py.File(traj, "r") as t:
        times = t["particles/all/position/time"][()]
        F = times.shape[0]
        check(len(pv["times"]) == F, f"{len(pv['times'])} time steps in ParaView for {F} frames")
        same(pv["times"], times, "time steps")
        check(blocks == ["particles", "contacts"], f"blocks at the last time step: {blocks}")
        allp = t["particles/all"]
        pos = allp["position/value"][-1]
        N = pos.shape[0]
        points = get("particles.points")
        # ParaView holds 3D points: z = 0
        same(None if points is None else points[:, :2], pos, "particle points vs position/value[-1]")
        check(points is not None and not points[:, 2].any(), "particle points have z != 0")
        same(get("particles.cell_sizes"), np.ones(N, dtype=np.int64), "particle cells are not single vertices")
        same(get("particles.cell_points"), np.arange(N), "particle vertices are not the points 0 .. N-1")
        want = {"diameter": allp["diameter"][()], "vx": allp["velocity/value"][-1, :, 0],
                "vy": allp["velocity/value"][-1, :, 1], "fx": allp["force/value"][-1, :, 0],
                "fy": allp["force/value"][-1, :, 1], "omega": allp["angular_velocity/value"][-1],
                "rattler": allp["rattler/value"][-1], "id": allp["id"][()]}
        for name, v in want.items():
            same(get("particles.point." + name), v, f"point array {name}")
        ct = t["contacts"]
        a, c = int(ct["start"][-1]), int(ct["count"][-1])
        i, j = ct["i"][a:a + c], ct["j"][a:a + c]
        pair = j >= 0
        P = int(pair.sum())
        check(bool(pair[:P].all()), "the last frame's disk-disk contacts are not its first rows")
        cpoints = get("contacts.points")
        same(None if cpoints is None else cpoints[:, :2], pos, "contact block's points vs position/value[-1]")
        same(get("contacts.cell_sizes"), np.full(P, 2, dtype=np.int64), f"contact cells are not {P} lines")
        ends = get("contacts.cell_points")
        ids = allp["id"][()]
        if check(ends is not None and ends.shape == (2 * P,), "contact cells' point ids"):
            # a line's points are the disks i and j: the same ids, the same positions
            same(ids[ends[0::2]], i[:P], "the lines' first points are not the disks i")
            same(ids[ends[1::2]], j[:P], "the lines' second points are not the disks j")
            same(pos[ends[0::2]], pos[np.searchsorted(ids, i[:P])], "the lines' first points are not at i")
        for name in CELL_ARRAYS:
            same(get("contacts.cell." + name), ct[name][a:a + P], f"cell array {name}")
        return F, N, P


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--read":
        read_with_paraview(sys.argv[2], sys.argv[3])
        return 0
    if len(sys.argv) == 4 and sys.argv[1] == "--render":
        render(sys.argv[2], sys.argv[3])
        return 0
    pvbatch = os.environ.get("PVBATCH") or shutil.which("pvbatch")
    if not pvbatch:
        print("SKIP: no pvbatch (Debian's paraview package) on PATH")
        return 77
    jamdem = os.path.abspath(sys.argv[1])
    png = sys.argv[sys.argv.index("--png") + 1] if "--png" in sys.argv else ""
    with tempfile.TemporaryDirectory(prefix="jamdem_paraview_") as d:
        with open(os.path.join(d, "scene.toml"), "w") as f:
            f.write(SCENE)
        r = subprocess.run([jamdem, "run", "scene.toml", "--out", "", "--png", "", "--quiet"], cwd=d,
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            print(f"FAIL: jamdem run: exit {r.returncode}\n{r.stderr}")
            return 1
        cmd = [pvbatch, "--force-offscreen-rendering", os.path.abspath(__file__), "--read",
               os.path.join(d, "t.h5.xdmf"), os.path.join(d, "pv.npz")]
        r = subprocess.run(cmd, cwd=d, capture_output=True, text=True, timeout=300)
        if r.returncode != 0 or not os.path.exists(os.path.join(d, "pv.npz")):
            print(f"FAIL: pvbatch: exit {r.returncode}\n{r.stdout}\n{r.stderr}")
            return 1
        if png:
            cmd = [pvbatch, "--force-offscreen-rendering", os.path.abspath(__file__), "--render",
                   os.path.join(d, "t.h5.xdmf"), os.path.abspath(png)]
            # Debian's ParaView renders through GLX even offscreen: without a display it
            # aborts, so then in xvfb-run's virtual one
            if not os.environ.get("DISPLAY") and shutil.which("xvfb-run"):
                cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24"] + cmd
            for attempt in range(3):  # xvfb-run's display is at times not up yet (no window: SIGABRT)
                r = subprocess.run(cmd, cwd=d, capture_output=True, text=True, timeout=300)
                if r.returncode == 0:
                    break
            if r.returncode != 0 or not os.path.exists(png):
                print(f"FAIL: pvbatch --render: exit {r.returncode}\n{r.stdout}\n{r.stderr[-3000:]}")
                return 1
        F, N, P = compare(os.path.join(d, "pv.npz"), os.path.join(d, "t.h5"))
    for f in failures:
        print("FAIL:", f)
    if failures:
        return 1
    print(f"paraview ok: {F} time steps, last: {N} disks with {', '.join(POINT_ARRAYS)}, "
          f"{P} contact lines with {', '.join(CELL_ARRAYS)}, equal to the file")
    return 0


if __name__ == "__main__":
    sys.exit(main())
