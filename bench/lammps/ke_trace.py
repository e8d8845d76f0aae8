#!/usr/bin/python3
"""Kinetic energy along the same K steps in LAMMPS and in jamdem (untimed).

usage: ke_trace.py JAMDEM LMP DIR K EVERY

DIR is a size directory of bench/vs_lammps.sh (DIR/conv from convert.py). Runs LAMMPS
(1 rank) and jamdem (simd backend, bit-identical to scalar) with five option sets that
separate the differences: the LAMMPS-like options, then one change at a time, then the
engine's default scene. Prints a markdown table of KE (translational + rotational) every
EVERY steps and the ratio of each jamdem column to LAMMPS at the last step.
"""
import os
import re
import subprocess
import sys

import h5py

HERE = os.path.dirname(os.path.abspath(__file__))

CONFIGS = [
    ("verlet, truncate, contact_point", "verlet", "truncate", "contact_point"),
    ("verlet, truncate, half_diameter", "verlet", "truncate", "half_diameter"),
    ("verlet, literal, contact_point", "verlet", "literal", "contact_point"),
    ("adams, truncate, contact_point", "adams", "truncate", "contact_point"),
    ("adams, literal, half_diameter (default)", "adams", "literal", "half_diameter"),
]


def main():
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    jamdem, lmp, d, k, every = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
    box = dict(line.strip().split("=") for line in open(os.path.join(d, "conv", "box.sh")))
    log = os.path.join(d, "trace_lammps.log")
    with open(log, "w") as o:
        subprocess.run([lmp, "-in", os.path.join(HERE, "in.jamdem"), "-log", "none",
                        "-var", "data", os.path.join(d, "conv", "state.data"), "-var", "steps", str(k),
                        "-var", "thermo", str(every), "-var", "xlo", box["XLO"], "-var", "xhi", box["XHI"],
                        "-var", "ylo", box["YLO"], "-var", "yhi", box["YHI"]],
                       stdout=o, stderr=subprocess.STDOUT, check=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    lam = {}
    on = False
    for line in open(log):
        if line.startswith("Step Atoms"):
            on = True
            continue
        if on and line.startswith("Loop time"):
            break
        if on and re.match(r"^\s*\d+\s", line):
            f = line.split()
            lam[int(f[0])] = float(f[4])
    cols = []
    for name, integ, slip, arm in CONFIGS:
        out = os.path.join(d, f"trace_{integ}_{slip}_{arm}.h5")
        subprocess.run([jamdem, "run", os.path.join(d, "conv", "scene.toml"), "--backend", "simd",
                        "--set", f"run.steps={k}", "--set", f"run.output_every={every}",
                        "--set", f'run.integrator="{integ}"', "--set", f'contact.slip="{slip}"',
                        "--set", f'contact.torque_arm="{arm}"', "--quiet", "--out", out], check=True)
        with h5py.File(out, "r") as f:
            cols.append(dict(zip((int(s) for s in f["timeseries/step"][:]),
                                 (float(e) for e in f["timeseries/kinetic_energy"][:]))))
    steps = sorted(lam)
    print(f"\nKinetic energy from the same state (N = {os.path.basename(d)[1:]}): LAMMPS 1 rank and "
          "jamdem (integrator, slip, torque_arm)\n")
    print("| step | LAMMPS | " + " | ".join(c[0] for c in CONFIGS) + " |")
    print("|---" * (2 + len(CONFIGS)) + "|")
    for s in steps:
        print(f"| {s} | {lam[s]:.5g} | " + " | ".join(
            f"{c[s]:.5g}" if s in c else "" for c in cols) + " |")
    last = steps[-1]
    print(f"| jamdem / LAMMPS at step {last} | 1 | " + " | ".join(
        f"{c[last] / lam[last]:.4g}" if last in c else "" for c in cols) + " |")


if __name__ == "__main__":
    main()
