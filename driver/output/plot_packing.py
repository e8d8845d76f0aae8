#!/usr/bin/python3
"""Draw a jamdem packing and its contact force network from an HDF5 output file.

usage: /usr/bin/python3 jamdem_plot.py RUN.h5 OUT.png

Disks in grey, each disk-disk contact as a line between the two centres whose width is
proportional to its normal force |F^n| (the mean force gives a line of 1.2 points), the
walls as a black frame. `jamdem run` calls it for `--png` / `output.png`; it needs
matplotlib and h5py (Debian python3-matplotlib, python3-h5py: call /usr/bin/python3).
"""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402


SCHEMA_VERSION = 3  # the layout of docs/hdf5.md this script reads


def main(h5_path, png_path):
    with h5py.File(h5_path, "r") as f:
        if f.attrs.get("format") == "jamdem checkpoint":
            sys.exit("%s is a jamdem checkpoint, not an output file: draw the output of the "
                     "run (--out), or resume it with `jamdem run --resume`" % h5_path)
        version = f.attrs.get("schema_version")
        if version != SCHEMA_VERSION:
            sys.exit("%s has schema_version %s; this script reads schema_version %d (docs/hdf5.md)"
                     % (h5_path, version, SCHEMA_VERSION))
        st = f["state"]
        ids, x, y, d = st["id"][:], st["x"][:], st["y"][:], st["diameter"][:]
        xlo, xhi, ylo, yhi = st["box"][:]
        ci, cj, fn = f["contacts/i"][:], f["contacts/j"][:], f["contacts/fn"][:]
        title = "jamdem: %d disks" % len(x)
        if "measurements" in f:
            m = f["measurements"]
            title += ", phi %.4f, p %.3g, Z %.2f, psi6 %.3f" % (
                m["phi"][0], m["pressure"][0], m["z"][0], m["psi6"][0])
        if "biaxial" in f:
            b = f["biaxial"]
            title += "\nE %.3f, nu %.3f (state after eps_yy %.3g)" % (
                b.attrs["E"], b.attrs["nu"], b["eps_yy"][-1])
    slot = {int(k): n for n, k in enumerate(ids)}
    pairs = [(slot[int(a)], slot[int(b)], abs(v)) for a, b, v in zip(ci, cj, fn) if b >= 0]
    fig, ax = plt.subplots(figsize=(8, 8 * (yhi - ylo) / (xhi - xlo)), dpi=120)
    ax.add_collection(PatchCollection([Circle((a, b), r / 2) for a, b, r in zip(x, y, d)],
                                      facecolor="0.85", edgecolor="0.55", linewidth=0.3))
    if pairs:
        seg = [((x[a], y[a]), (x[b], y[b])) for a, b, _ in pairs]
        force = np.array([v for _, _, v in pairs])
        width = 1.2 * force / force.mean() if force.mean() > 0 else np.ones_like(force)
        ax.add_collection(LineCollection(seg, linewidths=width, colors="firebrick"))
    ax.plot([xlo, xhi, xhi, xlo, xlo], [ylo, ylo, yhi, yhi, ylo], color="k", linewidth=1.5)
    ax.set_xlim(xlo - 0.5, xhi + 0.5)
    ax.set_ylim(ylo - 0.5, yhi + 0.5)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    # the text chunk Software marks the picture as jamdem's, which a later run may replace
    fig.savefig(png_path, metadata={"Software": "jamdem (plot_packing.py)"})


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
