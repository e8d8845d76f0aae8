#!/usr/bin/python3
"""Convert the /state of a jamdem HDF5 file into the inputs of a same-state benchmark.

usage: convert.py STATE.h5 OUTDIR

Writes, in OUTDIR:
  state.data   LAMMPS data file (atom_style sphere, 2D; z = 0, zlo/zhi = -0.5/0.5),
               Atoms: id type diameter density x y z, Velocities: id vx vy vz wx wy wz.
               The density column is 1; the input script must follow read_data with
               `set group all density/disc 1.0` (read_data gives 3D sphere masses).
  state.csv    jamdem particle file: id,x,y,vx,vy,omega,diameter
  scene.toml   jamdem scene reading state.csv (box.width, allow_overlap = true) with the
               contact law and run keys of the source scene (steps/output_every are set
               on the command line by the caller)
  box.sh       shell assignments XLO XHI YLO YHI N of the walls (LAMMPS wall positions)
Every number is written with 17 significant digits, so both engines start from the same
doubles. The tangential contact history (u^t) is not carried: both engines start with
zero history, and jamdem's Adams history restarts (as after any file read).
"""
import os
import sys

import h5py
import numpy as np

try:
    import tomllib  # Python >= 3.11
except ImportError:  # pragma: no cover
    tomllib = None


def g(v):
    return repr(float(v)) if np.isfinite(v) else "nan"


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    with h5py.File(src, "r") as f:
        if f.attrs.get("status") not in ("complete", b"complete"):
            sys.exit(f"{src}: not a complete jamdem file")
        st = f["state"]
        ids = st["id"][:].astype(np.int64)
        x, y = st["x"][:], st["y"][:]
        vx, vy = st["vx"][:], st["vy"][:]
        om, d = st["omega"][:], st["diameter"][:]
        xlo, xhi, ylo, yhi = (float(v) for v in st["box"][:])
        step = int(st.attrs.get("step", 0))
        scene_text = f["scene"][()]
        if isinstance(scene_text, bytes):
            scene_text = scene_text.decode()
    n = len(ids)
    width = xhi - xlo
    if abs((yhi - ylo) - width) > 1e-12 * max(1.0, width):
        sys.exit(f"{src}: box is not square ({xlo} {xhi} {ylo} {yhi}); jamdem needs a square box")

    # LAMMPS data file: keep the jamdem coordinates (walls at xlo..xhi, ylo..yhi).
    with open(os.path.join(out, "state.data"), "w") as o:
        o.write(f"jamdem state from {os.path.basename(src)} (2D, walls at the box edges)\n\n")
        o.write(f"{n} atoms\n1 atom types\n\n")
        o.write(f"{g(xlo)} {g(xhi)} xlo xhi\n{g(ylo)} {g(yhi)} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        o.write("Atoms # sphere\n\n")
        for k in range(n):
            o.write(f"{ids[k] + 1} 1 {g(d[k])} 1.0 {g(x[k])} {g(y[k])} 0.0\n")
        o.write("\nVelocities\n\n")
        for k in range(n):
            o.write(f"{ids[k] + 1} {g(vx[k])} {g(vy[k])} 0.0 0.0 0.0 {g(om[k])}\n")

    # jamdem CSV: walls at 0 and width, so shift by (xlo, ylo).
    with open(os.path.join(out, "state.csv"), "w") as o:
        o.write("id,x,y,vx,vy,omega,diameter\n")
        for k in range(n):
            o.write(f"{ids[k]},{g(x[k] - xlo)},{g(y[k] - ylo)},{g(vx[k])},{g(vy[k])},"
                    f"{g(om[k])},{g(d[k])}\n")

    # Scene: the contact law and run keys of the source, particles from the CSV.
    contact, run, density = {}, {}, 1.0
    if tomllib is not None:
        sc = tomllib.loads(scene_text)
        contact = sc.get("contact", {})
        run = sc.get("run", {})
        density = sc.get("particles", {}).get("density", 1.0)
    else:  # minimal reader of the resolved scene (flat key = value lines)
        sect = None
        for line in scene_text.splitlines():
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            if line.startswith("["):
                sect = line.strip("[]")
                continue
            key, val = (s.strip() for s in line.split("=", 1))
            val = val.strip('"') if val.startswith('"') else (
                val == "true" if val in ("true", "false") else float(val))
            if sect == "contact":
                contact[key] = val
            elif sect == "run":
                run[key] = val
            elif sect == "particles" and key == "density":
                density = val

    def tv(v, as_float=False):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        return repr(float(v)) if as_float else str(int(v))

    floats = ("kn", "kt", "eta_n", "eta_t", "mu", "dt", "skin")

    with open(os.path.join(out, "scene.toml"), "w") as o:
        o.write(f"# same state as state.data: /state of {os.path.basename(src)} "
                f"(its step {step}); u^t and the Adams history restart from zero\n")
        o.write(f"[box]\nwidth = {g(width)}\n\n")
        o.write(f'[particles]\nfile = "state.csv"\nallow_overlap = true\ndensity = {tv(density, True)}\n\n')
        o.write("[contact]\n")
        for k in ("kn", "kt", "eta_n", "eta_t", "mu", "slip", "normal_clamp", "torque_arm"):
            if k in contact:
                o.write(f"{k} = {tv(contact[k], k in floats)}\n")
        o.write("\n[run]\n")
        for k in ("dt", "integrator", "adams_order", "skin", "reorder_every"):
            if k in run:
                o.write(f"{k} = {tv(run[k], k in floats)}\n")

    with open(os.path.join(out, "box.sh"), "w") as o:
        o.write(f"XLO={g(xlo)}\nXHI={g(xhi)}\nYLO={g(ylo)}\nYHI={g(yhi)}\nN={n}\n")


if __name__ == "__main__":
    main()
