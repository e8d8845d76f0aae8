#!/usr/bin/python3
"""MDAnalysis (Debian's python3-mdanalysis), a reader of LAMMPS dumps that analysis scripts use
beside OVITO, reads the `dump custom` text a run writes (docs/trajectories.md); run by ctest as
Viewer.MDAnalysisReadsTheDump:

  mdanalysis_open.py JAMDEM          (with /usr/bin/python3, which has h5py)

runs JAMDEM on a small compaction that writes output.dump and its HDF5 file, opens the dump
with MDAnalysis's LAMMPSDUMP reader and checks: as many frames as the dump's TIMESTEP items, at
those timesteps; 1000 ... the run's disks with ids id + 1; at the last frame the positions equal
the run's /state x, y to float32 (MDAnalysis stores float32 and puts the origin at the box's
lower corner: x - xlo, y - ylo; z = 0 at the middle of the dump's z bounds -0.5 .. 0.5) and the
box lengths equal /state/box's. Prints "mdanalysis ok: ..." and exits 0, names each failure and
exits 1, exits 77 (ctest: skipped) when MDAnalysis is not installed.
"""
import os
import subprocess
import sys
import tempfile
import warnings

warnings.simplefilter("ignore", DeprecationWarning)  # MDAnalysis 2.4 imports xdrlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from paraview_open import SCENE as _PARAVIEW_SCENE  # noqa: E402  (the same small compaction)

SCENE = _PARAVIEW_SCENE.replace('trajectory = "t.h5"', 'dump = "t.dump"')


def main():
    try:
        import MDAnalysis as mda
    except ImportError:
        print("SKIP: MDAnalysis is not installed (apt-get install python3-mdanalysis)")
        return 77
    import h5py
    import numpy as np

    failures = []

    def check(cond, what):
        if not cond:
            failures.append(what)

    with tempfile.TemporaryDirectory() as d:
        with open(os.path.join(d, "s.toml"), "w") as f:
            f.write(SCENE)
        run = subprocess.run([os.path.abspath(sys.argv[1]), "run", "s.toml", "--out", "r.h5", "--png", "", "--quiet"], cwd=d,
                             capture_output=True, text=True)
        if run.returncode != 0:
            print("FAIL: the run failed:", run.stderr)
            return 1
        dump = os.path.join(d, "t.dump")
        check(os.path.exists(dump), "the scene wrote no dump")
        steps = []
        with open(dump) as f:
            lines = f.read().splitlines()
        for k, line in enumerate(lines):
            if line == "ITEM: TIMESTEP":
                steps.append(int(lines[k + 1]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "Guessed all Masses to 1.0": disks have no LAMMPS mass
            u = mda.Universe(dump, format="LAMMPSDUMP")
        with h5py.File(os.path.join(d, "r.h5"), "r") as r:
            ids = r["state/id"][()]
            x, y, box = r["state/x"][()], r["state/y"][()], r["state/box"][()]
        check(len(u.trajectory) == len(steps), f"{len(u.trajectory)} frames for {len(steps)} in the dump")
        read = [ts.data["step"] for ts in u.trajectory]
        check(read == steps, f"MDAnalysis's timesteps {read[:3]}... are not the dump's {steps[:3]}...")
        check(len(u.atoms) == len(ids), f"{len(u.atoms)} atoms for {len(ids)} disks")
        u.trajectory[-1]
        order = np.argsort(u.atoms.ids)
        check(np.array_equal(u.atoms.ids[order], ids + 1), "the atoms' ids are not the disks' ids + 1")
        pos = u.atoms.positions[order]
        want = np.c_[x - box[0], y - box[2]].astype(np.float32)
        check(np.allclose(pos[:, :2], want, rtol=2e-7, atol=1e-5), "last frame: positions differ from /state")
        check(np.allclose(pos[:, 2], 0.5), "last frame: z is not the middle of the z bounds")
        check(np.allclose(u.dimensions[:2], [box[1] - box[0], box[3] - box[2]], rtol=1e-6), "box lengths differ")
    for f in failures:
        print("FAIL:", f)
    if failures:
        return 1
    print(f"mdanalysis ok: {len(steps)} frames of {len(ids)} disks, the last equal to the run's /state")
    return 0


if __name__ == "__main__":
    sys.exit(main())
