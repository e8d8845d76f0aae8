#!/usr/bin/python3
"""Checks of what a protocol run keeps in its HDF5 file (docs/hdf5.md), run by ctest:

  check_packings.py JAMDEM CASE

CASE is one of the functions below named check_*. Each runs the binary on a small
pressure-target compaction with a biaxial test, reads the file with h5py and asserts;
a failed check exits non-zero with its message.
"""
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

# 200 disks compacted until a relaxed probe reaches p = 3e-3, then two biaxial increments.
# At this target the bisection takes jump 62 while the compaction has gone on to jump 63,
# so the run leaves a branch: the samples of steps 920-930 of the compaction.
SCENE = """[particles]
count = 200
seed = 4
[protocol]
kind = "compact"
strain_rate = 1e-2
pressure_target = 3e-3
max_relax_steps = 3000
[biaxial]
enabled = true
increments = 2
[run]
output_every = 5
"""


def run(jamdem, d, *args, ok=True):
    r = subprocess.run([jamdem, *args], cwd=d, capture_output=True, text=True, timeout=300)
    if ok:
        assert r.returncode == 0, f"jamdem {' '.join(args)}: exit {r.returncode}\n{r.stderr}"
    return r


def compact_run(jamdem, d, extra=()):
    with open(os.path.join(d, "cp.toml"), "w") as f:
        f.write(SCENE)
    run(jamdem, d, "run", "cp.toml", "--out", "cp.h5", "--png", "", "--quiet", *extra)
    return h5py.File(os.path.join(d, "cp.h5"), "r")


def rows(g):
    return len(g["phi"])


def check_every_dataset_is_described(jamdem, d):
    f = compact_run(jamdem, d)
    missing = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            for a in ("unit", "description"):
                if a not in obj.attrs:
                    missing.append(f"{name} ({a})")
            if obj.ndim == 2 and "columns" not in obj.attrs:
                missing.append(f"{name} (columns)")

    f.visititems(visit)
    assert not missing, "datasets without their attributes: " + ", ".join(missing[:20])
    for a in ("units", "command_line", "engine", "engine_commit", "schema_version"):
        assert a in f.attrs, f"root attribute {a} missing"
    assert "cp.toml" in f.attrs["command_line"], f.attrs["command_line"]
    assert "k_n" in f.attrs["units"]
    assert "[protocol]" in f["scene"][()].decode()


def check_every_measured_packing_is_stored(jamdem, d):
    f = compact_run(jamdem, d)
    groups = {"measurements": 1, "probes": rows(f["probes"]), "biaxial": rows(f["biaxial"])}
    assert groups["probes"] >= 3 and groups["biaxial"] == 3, groups
    for g, n in groups.items():
        packs = f[g]["packings"]
        assert sorted(packs.keys(), key=int) == [str(k) for k in range(n)], (g, list(packs.keys()))
        for k in range(n):
            p = packs[str(k)]
            st, ct = p["state"], p["contacts"]
            # the stored state is the row's relaxed state: its step and contact counts
            assert st.attrs["step"] == f[g]["step"][k], (g, k, st.attrs["step"], f[g]["step"][k])
            walls = int(np.sum(ct["j"][:] < 0))
            assert walls == f[g]["n_wall_contacts"][k], (g, k, walls)
            assert len(ct["j"]) - walls == f[g]["n_contacts"][k], (g, k)
            n_disks = len(st["id"])
            assert np.isclose(np.sum(st["rattler"][:]) / n_disks, f[g]["rattler_fraction"][k]), (g, k)
            for name in ("i", "j", "fn", "ft", "ut", "sliding"):
                assert len(ct[name]) == len(ct["i"]), (g, k, name)
            # sliding: |F^t| at the cap mu |F^n| (mu = 0.4), and no other
            ft, fn, sl = np.abs(ct["ft"][:]), np.abs(ct["fn"][:]), ct["sliding"][:] == 1
            assert np.all(ft[sl] >= 0.4 * fn[sl] * (1 - 1e-9)), (g, k)
            assert np.all(ft[~sl] < 0.4 * fn[~sl] * (1 - 1e-9) + 1e-300), (g, k)
    # the relaxed packing and biaxial row 0 are one state: stored once, linked
    a = f["measurements/packings/0"]
    b = f["biaxial/packings/0"]
    assert h5py.h5o.get_info(a.id).addr == h5py.h5o.get_info(b.id).addr, "not a link to one group"
    # the final state of the run is the last biaxial increment
    last = f["biaxial/packings/2/state"]
    assert last.attrs["state_hash"] == f["state"].attrs["state_hash"]
    assert np.array_equal(last["x"][:], f["state/x"][:])


def check_final_keeps_only_the_final_packing(jamdem, d):
    f = compact_run(jamdem, d, ("--set", 'output.packings="final"'))
    assert "packings" in f["measurements"], list(f["measurements"].keys())
    for g in ("probes", "biaxial"):
        assert "packings" not in f[g], f"{g} kept packings with output.packings = final"


def check_time_series_follows_the_kept_path(jamdem, d):
    f = compact_run(jamdem, d)
    ts = f["timeseries/step"][:]
    assert np.all(np.diff(ts) > 0), "the time series goes back in steps"
    assert np.max(np.diff(ts)) <= 5, f"a gap of {np.max(np.diff(ts))} steps in the kept path"
    branch = f["timeseries"].attrs["branch_step"]
    chosen = f["compaction"].attrs["chosen_jump"]
    jumps, steps = f["compaction/jump"][:], f["compaction/step"][:]
    assert steps[list(jumps).index(chosen)] == branch, (chosen, branch)
    # the relaxation of the chosen probe is in the series: up to its relaxed step
    relaxed = f["measurements/step"][0]
    assert np.any(ts == relaxed) and np.all(np.isin(np.arange(branch, relaxed + 1, 5), ts))
    assert ts[-1] == f["state"].attrs["step"]
    # the compaction went on past the chosen jump; those samples are the discarded branch
    assert jumps[-1] > chosen, "the scene no longer leaves a branch: change pressure_target"
    disc = f["timeseries_discarded/step"][:]
    assert len(disc) > 0 and np.all(disc > branch) and np.all(disc <= steps[-1]), disc
    # (the fork and the compaction step alike until the compaction's next jump, so the samples
    # of both branches agree up to there; after it only the fork's are in /timeseries)

def check_restart_from_a_stored_packing(jamdem, d):
    compact_run(jamdem, d)
    with open(os.path.join(d, "again.toml"), "w") as f:
        f.write('[particles]\nfile = "cp.h5"\npacking = "/biaxial/packings/1"\n[run]\nsteps = 0\n')
    run(jamdem, d, "run", "again.toml", "--out", "again.h5", "--png", "", "--quiet")
    src = h5py.File(os.path.join(d, "cp.h5"), "r")["biaxial/packings/1"]
    out = h5py.File(os.path.join(d, "again.h5"), "r")
    for k in ("id", "x", "y", "vx", "vy", "theta", "omega", "diameter", "box"):
        assert np.array_equal(src["state/" + k][:], out["state/" + k][:]), k

    def network(g):
        c = g["contacts"]
        return {frozenset((int(i), int(j))): (u, fn) for i, j, u, fn in zip(c["i"][:], c["j"][:], c["ut"][:], c["fn"][:])}

    a, b = network(src), network(out)
    assert a.keys() == b.keys(), "the restarted packing has other contacts"
    assert all(a[k][0] == b[k][0] for k in a), "u^t was not restored"
    assert all(a[k][1] == b[k][1] for k in a), "the normal forces differ"
    # a group that is not a stored packing is refused with its name
    with open(os.path.join(d, "bad.toml"), "w") as f:
        f.write('[particles]\nfile = "cp.h5"\npacking = "/biaxial/packings/9"\n[run]\nsteps = 0\n')
    r = run(jamdem, d, "run", "bad.toml", ok=False)
    assert r.returncode == 2 and "/biaxial/packings/9" in r.stderr, (r.returncode, r.stderr)
    with open(os.path.join(d, "box.toml"), "w") as f:
        f.write('[box]\nwidth = 3\n[particles]\nfile = "cp.h5"\n[run]\nsteps = 0\n')
    r = run(jamdem, d, "run", "box.toml", ok=False)
    assert r.returncode == 2 and "box.width" in r.stderr, (r.returncode, r.stderr)


def check_stored_packing_opens_as_a_dump(jamdem, d):
    """The recipe of docs/trajectories.md: a run of 0 steps from a stored packing writes it
    as one frame of a LAMMPS dump and a contact dump, with the packing's numbers."""
    compact_run(jamdem, d)
    with open(os.path.join(d, "show.toml"), "w") as f:
        f.write('[particles]\nfile = "cp.h5"\npacking = "/biaxial/packings/2"\n[run]\nsteps = 0\n'
                '[output]\ndump = "packing.dump"\ndump_contacts = "packing.contacts.dump"\n')
    run(jamdem, d, "run", "show.toml", "--out", "", "--png", "", "--quiet")
    src = h5py.File(os.path.join(d, "cp.h5"), "r")["biaxial/packings/2"]
    lines = open(os.path.join(d, "packing.dump")).read().split("\n")
    assert lines[0] == "ITEM: TIMESTEP" and lines[2] == "ITEM: NUMBER OF ATOMS", lines[:4]
    n = int(lines[3])
    assert n == len(src["state/id"]), (n, len(src["state/id"]))
    cols = lines[8].split()[2:]
    rows = [l.split() for l in lines[9:9 + n]]
    ids = np.array([int(r[cols.index("id")]) for r in rows]) - 1  # LAMMPS ids start at 1
    x = np.array([float(r[cols.index("x")]) for r in rows])
    order = np.argsort(ids)
    assert np.array_equal(ids[order], src["state/id"][:])
    assert np.array_equal(x[order], src["state/x"][:]), "positions differ from the stored packing"
    clines = open(os.path.join(d, "packing.contacts.dump")).read().split("\n")
    m = int(clines[3])
    disk_disk = int(np.sum(src["contacts/j"][:] >= 0))
    assert m == disk_disk, (m, disk_disk)


if __name__ == "__main__":
    jamdem, case = os.path.abspath(sys.argv[1]), sys.argv[2]
    with tempfile.TemporaryDirectory(prefix="jamdem_packings_") as d:
        globals()["check_" + case](jamdem, d)
    print(f"{case}: ok")
