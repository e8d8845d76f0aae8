#!/usr/bin/python3
"""Same contact, both engines: two-disk checks of the jamdem <-> LAMMPS mapping.

usage: check_law.py JAMDEM LMP WORKDIR

Two scenes start without contact (so neither engine's start-up matters), then collide:
  pair: a large and a small disk, oblique approach with spins, mu = 0.05 (they slip);
  wall: a disk hits the left wall spinning, another runs into the bottom-right corner.
A third starts in contact, with a tangential velocity, and runs 1 step:
  start: shows the start-up force (LAMMPS: the stored history, zero; jamdem: u^t + v^t dt).
Each runs in LAMMPS (bench/lammps/in.jamdem) and in jamdem with integrator = verlet,
slip = truncate and both torque arms; prints max |difference| of x, y, vx, vy, omega
after the steps. An exact mapping gives differences of a few ulps (1e-16).
"""
import os
import subprocess
import sys

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

CASES = {
    "pair": dict(steps=80, mu=0.05, box=10.0, disks=[
        (5.0, 5.0, 0.3, 0.1, 0.2, 1.0),
        (6.05, 5.2, -0.2, -0.1, -0.5, 0.7142857142857143)]),
    "wall": dict(steps=150, mu=0.05, box=10.0, disks=[
        (0.8, 5.0, -0.2, 0.1, 0.5, 1.0),
        (9.3, 0.7, 0.15, -0.12, -0.3, 0.7142857142857143)]),
    "start": dict(steps=1, mu=1000.0, eta=0.0, box=10.0, disks=[
        (5.0, 5.0, 0.0, 0.1, 0.0, 1.0),
        (5.9, 5.0, 0.0, 0.0, 0.0, 1.0)]),
}


def run_case(jamdem, lmp, work, name, c):
    d = os.path.join(work, name)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "s.csv"), "w") as o:
        o.write("id,x,y,vx,vy,omega,diameter\n")
        for k, (x, y, vx, vy, w, dia) in enumerate(c["disks"]):
            o.write(f"{k},{x!r},{y!r},{vx!r},{vy!r},{w!r},{dia!r}\n")
    with open(os.path.join(d, "s.data"), "w") as o:
        o.write(f"check {name}\n\n{len(c['disks'])} atoms\n1 atom types\n\n")
        o.write(f"0.0 {c['box']!r} xlo xhi\n0.0 {c['box']!r} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        o.write("Atoms # sphere\n\n")
        for k, (x, y, vx, vy, w, dia) in enumerate(c["disks"]):
            o.write(f"{k + 1} 1 {dia!r} 1.0 {x!r} {y!r} 0.0\n")
        o.write("\nVelocities\n\n")
        for k, (x, y, vx, vy, w, dia) in enumerate(c["disks"]):
            o.write(f"{k + 1} {vx!r} {vy!r} 0.0 0.0 0.0 {w!r}\n")
    with open(os.path.join(d, "s.toml"), "w") as o:
        o.write(f'[box]\nwidth = {c["box"]!r}\n[particles]\nfile = "s.csv"\nallow_overlap = true\n'
                f'[contact]\nmu = {c["mu"]!r}\neta_n = {c.get("eta", 0.35)!r}\n'
                f'eta_t = {c.get("eta", 0.35)!r}\nslip = "truncate"\n'
                f'[run]\nintegrator = "verlet"\nsteps = {c["steps"]}\n')
    b = repr(c["box"])
    subprocess.run([lmp, "-in", os.path.join(HERE, "in.jamdem"), "-log", "none", "-screen", "none",
                    "-var", "data", "s.data", "-var", "steps", str(c["steps"]),
                    "-var", "xlo", "0", "-var", "xhi", b, "-var", "ylo", "0", "-var", "yhi", b,
                    "-var", "mu", repr(c["mu"]), "-var", "eta_n", repr(c.get("eta", 0.35)),
                    "-var", "dump", "final_lammps"],
                   cwd=d, check=True, stdout=subprocess.DEVNULL)
    lam = np.loadtxt(os.path.join(d, "final_lammps"), skiprows=9)[:, 1:6]
    out = {}
    for arm in ("contact_point", "half_diameter"):
        subprocess.run([jamdem, "run", "s.toml", "--quiet", "--out", f"j_{arm}.h5",
                        "--set", f'contact.torque_arm="{arm}"'], cwd=d, check=True)
        with h5py.File(os.path.join(d, f"j_{arm}.h5"), "r") as f:
            s = f["state"]
            jam = np.column_stack([s[k][:] for k in ("x", "y", "vx", "vy", "omega")])
        out[arm] = np.abs(jam - lam).max(axis=0)
    return out


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    jamdem, lmp, work = sys.argv[1:]
    print("law check: max |jamdem - LAMMPS| after the steps (x, y, vx, vy, omega)")
    for name, c in CASES.items():
        res = run_case(jamdem, lmp, work, name, c)
        for arm, dv in res.items():
            print(f"  {name:5s} {c['steps']:4d} steps  torque_arm={arm:13s} " +
                  " ".join(f"{v:.1e}" for v in dv))


if __name__ == "__main__":
    main()
