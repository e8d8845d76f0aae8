#!/usr/bin/env python3
"""The final state of a jamdem run (HDF5 /state) as a particle CSV with the walls moved to 0,
and a relax scene reading it, so that `jamdem check` and `jamdem run` see the packing a job
made (docs/stability.md). Usage: /usr/bin/python3 bench/packing_csv.py RUN.h5 OUT_PREFIX
writes OUT_PREFIX.csv and OUT_PREFIX.toml (contact law from the run's resolved scene)."""
import re
import sys

import h5py


def main(h5, prefix):
    with h5py.File(h5, "r") as f:
        st = f["state"]
        box = st["box"][:]  # xlo, xhi, ylo, yhi
        cols = [st[k][:] for k in ("id", "x", "y", "vx", "vy", "omega", "diameter")]
        scene = f["scene"][()]
        scene = scene.decode() if isinstance(scene, bytes) else str(scene)
    xlo, xhi, ylo, yhi = (float(v) for v in box[:4])
    with open(prefix + ".csv", "w") as out:
        out.write("id,x,y,vx,vy,omega,diameter\n")
        for i, x, y, vx, vy, w, d in zip(*cols):
            out.write(f"{int(i)},{x - xlo!r},{y - ylo!r},{vx!r},{vy!r},{w!r},{d!r}\n")
    contact = re.search(r"\[contact\](.*?)(\n\[|\Z)", scene, re.S)
    run = re.search(r"\[run\](.*?)(\n\[|\Z)", scene, re.S)
    name = prefix.rsplit("/", 1)[-1]
    with open(prefix + ".toml", "w") as out:
        out.write(f"# the final packing of {h5}\n[box]\nwidth = {xhi - xlo!r}\nheight = {yhi - ylo!r}\n")
        out.write(f'[particles]\nfile = "{name}.csv"\nallow_overlap = true\n')
        out.write("[contact]" + (contact.group(1) if contact else "\n"))
        if run:
            keep = [l for l in run.group(1).splitlines() if re.match(r"\s*(dt|integrator|adams_order)\s*=", l)]
            out.write("\n[run]\n" + "\n".join(keep) + "\n")
        out.write('[protocol]\nkind = "relax"\n')


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
