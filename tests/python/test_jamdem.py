"""`import jamdem` (docs/python.md): scenes, the simulation and its phases, the state as numpy
arrays, the same bits as `jamdem run`. Run by ctest (Python.*) with PYTHONPATH at the build's
python/ and JAMDEM_BIN the command-line binary."""
import json
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import jamdem

JAMDEM = os.environ.get("JAMDEM_BIN", "jamdem")

# A small jammed compaction with a biaxial test: 300 disks to phi 0.84, two increments.
SMALL = {"particles": {"count": 300, "phi": 0.5, "seed": 3},
         "contact": {"mu": 0.4},
         "protocol": {"kind": "compact", "phi_target": 0.84},
         "biaxial": {"enabled": True, "increments": 2}}


def cli_json(tmp_path, scene_toml=None, sets=()):
    cmd = [JAMDEM, "run"]
    if scene_toml is not None:
        path = tmp_path / "scene.toml"
        path.write_text(scene_toml)
        cmd.append(str(path))
    cmd += ["--out", "", "--png", "", "--json", "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_version_and_commit_are_the_binarys():
    out = subprocess.run([JAMDEM, "--version"], capture_output=True, text=True)
    assert jamdem.__version__ in out.stdout
    assert jamdem.engine_commit.split("-")[0] in out.stdout


# ---- scenes

def test_scene_errors_carry_key_and_reason():
    with pytest.raises(jamdem.SceneError) as e:
        jamdem.scene({"contact": {"mu": -1.0}})
    assert e.value.key == "contact.mu" and e.value.where == "<dict>"
    assert "out of range" in e.value.reason and "[0, inf)" in e.value.reason
    assert str(e.value) == "<dict>: key 'contact.mu': " + e.value.reason
    assert isinstance(e.value, ValueError)
    with pytest.raises(jamdem.SceneError) as e:
        jamdem.scene({"run": {"dtt": 0.01}})
    assert e.value.key == "run.dtt" and "unknown key" in e.value.reason
    with pytest.raises(jamdem.SceneError) as e:
        jamdem.scene("[run]\ndt = \"x\"\n")
    assert e.value.key == "run.dt" and e.value.where == "<string>:2"
    with pytest.raises(jamdem.SceneError) as e:
        jamdem.scene(None, set=["box.width=-3"])
    assert e.value.key == "box.width"


def test_scene_error_messages_are_the_command_lines(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[contact]\nmu = -1\n")
    with pytest.raises(jamdem.SceneError) as e:
        jamdem.scene(bad)
    out = subprocess.run([JAMDEM, "run", str(bad)], capture_output=True, text=True)
    assert out.returncode == 2
    assert str(e.value) in out.stderr
    assert e.value.where == f"{bad}:2"


def test_a_dict_a_string_and_a_file_give_one_scene(tmp_path):
    d = {"particles": {"count": 50, "phi": 0.3, "diameters": [1.0, 0.8]}, "run": {"steps": 10}}
    text = "[particles]\ncount = 50\nphi = 0.3\ndiameters = [1.0, 0.8]\n[run]\nsteps = 10\n"
    f = tmp_path / "s.toml"
    f.write_text(text)
    a, b, c = jamdem.scene(d), jamdem.scene(text), jamdem.scene(f)
    strip = lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("# resolved from"))
    assert strip(a.toml) == strip(b.toml) == strip(c.toml)
    assert a.count == 50 and a.kind == "run"


# ---- the same bits as the command line

def test_the_default_scene_gives_the_command_lines_hash(tmp_path):
    sim = jamdem.Simulation()
    summary = sim.run()
    cli = cli_json(tmp_path)
    assert summary["state_hash"] == cli["state_hash"] == sim.state_hash
    assert summary["E"] == cli["E"] and summary["phi"] == cli["phi"]


def test_the_compaction_written_as_phases_gives_the_command_lines_bits(tmp_path):
    sim = jamdem.Simulation(SMALL)
    while sim.jump()["phi"] < 0.84:
        pass
    r = sim.relax()
    for _ in range(2):
        sim.biaxial_increment()
    res = sim.results()
    cli = cli_json(tmp_path, jamdem.scene(SMALL).toml)
    assert sim.state_hash == cli["state_hash"]
    assert r["phi"] == pytest.approx(cli["phi"], rel=1e-9)
    assert r["static"] and r["pressure"] > 0
    assert res["E"] == pytest.approx(cli["E"], rel=1e-9)
    assert res["nu"] == pytest.approx(cli["nu"], rel=1e-9)
    assert len(res["biaxial"]) == 3  # the relaxed packing and two increments


def test_every_backend_gives_the_same_bits():
    hashes = set()
    for backend, threads in (("scalar", 1), ("simd", 1), ("omp", 2), ("omp-simd", 2)):
        sim = jamdem.Simulation(SMALL, backend=backend, threads=threads, parallel_min=0)
        for _ in range(20):
            sim.jump()
        hashes.add(sim.state_hash)
    assert len(hashes) == 1


# ---- the state as numpy arrays

def test_views_are_the_engines_storage_and_writes_reach_the_engine():
    sim = jamdem.Simulation(SMALL)
    sim.step(200)
    v = sim.views()
    w = sim.views()
    assert np.shares_memory(v.x, w.x)  # no copy
    assert v.x.shape == (sim.n,)
    k = int(np.argmax(v.id == 7))
    before = sim.state()
    i7 = int(np.searchsorted(before["id"], 7))
    assert before["x"][i7] == v.x[k]
    v.x[k] += 0.01  # a write through the view
    after = sim.state()
    assert after["x"][i7] == before["x"][i7] + 0.01
    assert after["state_hash"] != before["state_hash"]
    # the engine steps from the written state: a copy made before the write differs after a step
    twin = jamdem.Simulation(SMALL)
    twin.step(200)
    assert twin.state_hash == before["state_hash"]
    sim.step(1)
    twin.step(1)
    assert sim.state_hash != twin.state_hash


def test_forces_and_ids_are_read_only_and_views_go_stale():
    sim = jamdem.Simulation(SMALL)
    sim.step(10)
    v = sim.views()
    for name in ("fx", "fy", "diameter", "id", "torque"):
        with pytest.raises(ValueError):
            getattr(v, name)[0] = 1
    sim.step(1)
    with pytest.raises(jamdem.StaleViewError):
        v.x


def test_state_and_contacts_agree_with_the_measurement():
    sim = jamdem.Simulation(SMALL)
    while sim.jump()["phi"] < 0.84:
        pass
    r = sim.relax()
    c = sim.contacts()
    pairs = c["j"] >= 0
    assert int(pairs.sum()) == r["n_contacts"]
    assert int((~pairs).sum()) == r["n_wall_contacts"]
    assert np.mean(c["fn"][pairs] < 0) > 0.99  # repulsive (docs/hdf5.md: F^n < 0 pushes apart)
    assert c["sliding"].dtype == bool and len(c["ut"]) == len(c["i"])
    s = sim.state()
    assert np.all(np.diff(s["id"]) > 0) and len(s["x"]) == sim.n
    assert s["state_hash"] == sim.state_hash == r["state_hash"]
    assert np.isclose(s["rattler"].mean(), r["rattler_fraction"])


# ---- copies, checkpoints, interruption

def test_a_fork_is_independent_and_backend_free():
    sim = jamdem.Simulation(SMALL)
    for _ in range(30):
        sim.jump()
    h = sim.state_hash
    fork = sim.copy(backend="scalar")
    fork.relax()
    assert sim.state_hash == h and fork.state_hash != h
    again = sim.copy()
    again.relax()
    assert again.state_hash == fork.state_hash


def test_checkpoint_and_resume_continue_with_the_same_bits(tmp_path):
    sim = jamdem.Simulation(SMALL)
    for _ in range(10):
        sim.jump()
    path = tmp_path / "sim.ckpt"
    sim.checkpoint(path)
    for _ in range(10):
        sim.jump()
    r = sim.relax()
    back = jamdem.Simulation.resume(path, backend="scalar")
    for _ in range(10):
        back.jump()
    same = lambda a, b: a == b or (a != a and b != b)  # NaN (pressure_drift of a short relaxation)
    rb = back.relax()
    assert rb.keys() == r.keys() and all(same(rb[k], r[k]) for k in r)
    assert back.state_hash == sim.state_hash
    assert back.results()["compaction"] == sim.results()["compaction"]
    with pytest.raises(jamdem.CheckpointError):
        jamdem.Simulation.resume(tmp_path / "missing.ckpt")
    out = subprocess.run([JAMDEM, "run", "--resume", str(path)], capture_output=True, text=True)
    assert out.returncode == 2 and "jamdem.Simulation.resume" in out.stderr


def test_one_simulation_runs_one_call_at_a_time():
    sim = jamdem.Simulation(SMALL)
    errors = []
    worker = threading.Thread(target=lambda: sim.step(3000000))  # seconds of work
    worker.start()
    time.sleep(0.3)
    for call in (lambda: sim.step(1), sim.state, sim.views, lambda: sim.state_hash):
        try:
            call()
        except RuntimeError as e:
            errors.append(str(e))
    worker.join()
    assert len(errors) == 4 and all("another thread" in e for e in errors)
    assert sim.step_count == 3000000


def test_ctrl_c_stops_a_long_call_with_keyboard_interrupt():
    sim = jamdem.Simulation(SMALL)
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sim.step(10**9)
    assert time.monotonic() - t0 < 10
    assert 0 < sim.step_count < 10**9
    sim.step(1)  # the simulation goes on afterwards


# ---- output files

def test_read_gives_every_dataset_with_its_unit(tmp_path):
    sim = jamdem.Simulation(SMALL)
    out = tmp_path / "run.h5"
    summary = sim.run(out=out)
    f = jamdem.read(out)
    assert f["@attrs"]["engine_commit"] == jamdem.engine_commit[:len(f["@attrs"]["engine_commit"])]
    m = f["measurements"]
    assert m["phi"][0] == pytest.approx(summary["phi"], rel=1e-9)
    assert m["@meta"]["phi"]["unit"] == "1"
    s = sim.state()
    np.testing.assert_array_equal(f["state"]["x"], s["x"])
    assert sorted(k for k in f["biaxial"]["packings"] if not k.startswith("@")) == ["0", "1", "2"]
