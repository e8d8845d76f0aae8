#!/usr/bin/python3
"""Draw a jamdem packing and its contact force network from an HDF5 output file.

usage: /usr/bin/python3 jamdem_plot.py RUN.h5 OUT.png

Draws /state, the last state of the run (docs/hdf5.md): the disks in two shades of grey,
the large and the small size; rattlers (/state/rattler) white, hatched and outlined in
blue; each disk-disk contact as a line between the two centres whose width is
proportional to its normal force |F^n| (the mean force gives a line of 1.2 points), dark
red, or orange where the contact slides (/contacts/sliding: |F^t| at the Coulomb cap);
the walls as a black frame (a periodic axis of box.boundary: its edges dashed, and a contact
across it drawn from the first centre to the nearest image of the second). The legend below gives the disk kinds and a scale of line
widths with their |F^n|. The text above names the state drawn and its measured numbers:
the biaxial increment it is (for a compaction with the biaxial test, whose /state is its
last increment, not the relaxed packing of /measurements), the measured packing, the
p(phi) fork, or only its step and time when no measurement is of it. Units are those of
docs/model.md: lengths in d (the large diameter), forces in k_n d, pressures and moduli
in k_n. `jamdem run` calls it for `--png` / `output.png`; it needs matplotlib and h5py
(Debian python3-matplotlib, python3-h5py: call /usr/bin/python3).
"""
import sys
import tomllib

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch  # noqa: E402


SCHEMA_VERSION = 3  # the layout of docs/hdf5.md this script reads
LINE_PER_MEAN_FORCE = 1.2  # points of line width for the mean |F^n|
WIDEST = 4  # times the mean |F^n|: larger forces are drawn at this width (collisions in a gas)
FORCE = "firebrick"  # a sticking contact
SLIDING = "darkorange"  # a sliding contact
RATTLER = "tab:blue"  # the outline of a rattler
SHADES = ("0.84", "0.66")  # large, small disks
FONT = 8  # points at the picture's own size (6 inches wide): what a printed figure needs


def nice(v):
    """v rounded down to 1, 2 or 5 times a power of ten."""
    if not v > 0:
        return v
    e = np.floor(np.log10(v))
    m = v / 10**e
    return (5 if m >= 5 else 2 if m >= 2 else 1) * 10**e


def g(v):
    return "%.3g" % v


def row_of(group, step):
    """The last row of a measurement group whose `step` is the drawn state's, or None."""
    if group is None or "step" not in group:
        return None
    rows = np.nonzero(group["step"][:] == step)[0]
    return int(rows[-1]) if len(rows) else None


def numbers(group, k):
    """phi, p, Z (without rattlers where the file has it) of row k of a measurement group."""
    z = group["z_no_rattlers"][k] if "z_no_rattlers" in group else group["z"][k]
    zname = "Z (no rattlers)" if "z_no_rattlers" in group else "Z"
    return (r"$\phi$ = %.4f, $p$ = %s $k_n$, %s = %.2f"
            % (group["phi"][k], g(group["pressure"][k]), zname.replace("Z", "$Z$"), z))


def describe(f, n):
    """Two lines: which state /state is, and its numbers (or the run's, said of what)."""
    st = f["state"]
    step = int(st.attrs.get("step", -1))
    time = float(st.attrs.get("time", np.nan))
    head = "%d disks, step %d (t = %.5g)" % (n, step, time)
    b = f.get("biaxial")
    k = row_of(b, step)
    if k is not None:
        last = len(b["step"]) - 1
        what = ("the relaxed packing before the biaxial test" if k == 0 else
                r"after biaxial increment %d of %d, $\varepsilon_{yy}$ = %s" % (k, last, g(b["eps_yy"][k])))
        lines = ["%s: %s" % (head, what), numbers(b, k)]
        if "E" in b.attrs:
            lines[1] += r"; biaxial test: $E$ = %.3f $k_n$, $\nu$ = %.3f" % (b.attrs["E"], b.attrs["nu"])
        return lines
    m = f.get("measurements")
    k = row_of(m, step)
    pc = f.get("pressure_curve")
    kc = row_of(pc, step)
    if kc is not None:
        return ["%s: the p($\\phi$) fork at target $\\phi$ = %s" % (head, g(pc["phi_target"][kc])),
                numbers(pc, kc)]
    if k is not None:
        return ["%s: the relaxed, measured packing" % head, numbers(m, k)]
    return ["%s: the last state of the run (no measurement of it in the file)" % head, ""]


def periodic_axes(f):
    """(x, y): whether the run's box is periodic along each axis (box.boundary of /scene)."""
    try:
        text = f["scene"][()]
        scene = tomllib.loads(text.decode() if isinstance(text, bytes) else str(text))
    except (KeyError, tomllib.TOMLDecodeError):
        return False, False
    b = scene.get("box", {}).get("boundary", "walls")
    b = [b, b] if isinstance(b, str) else list(b)
    return b[0] == "periodic", b[1] == "periodic"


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
        rattler = st["rattler"][:].astype(bool) if "rattler" in st else np.zeros(len(x), bool)
        xlo, xhi, ylo, yhi = st["box"][:]
        c = f["contacts"]
        ci, cj, fn = c["i"][:], c["j"][:], c["fn"][:]
        sliding = c["sliding"][:].astype(bool) if "sliding" in c else np.zeros(len(ci), bool)
        lines = describe(f, len(x))
        px, py = periodic_axes(f)
    if rattler.all():  # no load-bearing network (a gas): every disk is drawn by its size
        rattler[:] = False
        lines[-1] = "; ".join(l for l in (lines[-1], "no load-bearing network: every disk is a rattler") if l)
    slot = {int(k): n for n, k in enumerate(ids)}
    disk = cj >= 0
    a = np.array([slot[int(v)] for v in ci[disk]], int)
    b = np.array([slot[int(v)] for v in cj[disk]], int)
    force, slides = np.abs(fn[disk]), sliding[disk]

    width, top, bottom = 6.0, 0.42, 0.52  # inches: the picture, the text above, the legends below
    pad = 0.3  # d of margin around the walls
    ax_w = 0.97 * width
    ax_h = ax_w * (yhi - ylo + 2 * pad) / (xhi - xlo + 2 * pad)
    height = top + ax_h + bottom
    fig = plt.figure(figsize=(width, height), dpi=200)
    ax = fig.add_axes([(1 - ax_w / width) / 2, bottom / height, ax_w / width, ax_h / height])
    sizes = np.unique(d)
    large = d >= sizes.max() - 1e-12
    disks, scale = [], []  # the two legends: disk kinds and sliding contacts; line widths
    for sel, shade, label in ((large & ~rattler, SHADES[0], "d = %s" % g(sizes.max())),
                              (~large & ~rattler, SHADES[1], "d = %s" % g(sizes.min()))):
        if sel.any():
            ax.add_collection(PatchCollection([Circle((u, v), r / 2) for u, v, r in zip(x[sel], y[sel], d[sel])],
                                              facecolor=shade, edgecolor="0.45", linewidth=0.25))
            disks.append(Patch(facecolor=shade, edgecolor="0.45", linewidth=0.5,
                                 label=("disk" if len(sizes) == 1 else label)))
    if rattler.any():
        ax.add_collection(PatchCollection([Circle((u, v), r / 2) for u, v, r in zip(x[rattler], y[rattler], d[rattler])],
                                          facecolor="white", edgecolor=RATTLER, hatch="/////", linewidth=0.6))
        disks.append(Patch(facecolor="white", edgecolor=RATTLER, hatch="/////", linewidth=0.6,
                             label="rattler (%d)" % rattler.sum()))
    mean = force.mean() if len(force) and force.mean() > 0 else 0.0
    if len(force):
        lw = (LINE_PER_MEAN_FORCE * np.minimum(force / mean, WIDEST) if mean > 0
              else np.full(len(force), LINE_PER_MEAN_FORCE))
        dx, dy = x[b] - x[a], y[b] - y[a]  # across a periodic axis: to the nearest image
        if px:
            dx -= (xhi - xlo) * np.round(dx / (xhi - xlo))
        if py:
            dy -= (yhi - ylo) * np.round(dy / (yhi - ylo))
        seg = np.stack([np.column_stack([x[a], y[a]]), np.column_stack([x[a] + dx, y[a] + dy])], axis=1)
        for sel, color in ((~slides, FORCE), (slides, SLIDING)):
            if sel.any():
                ax.add_collection(LineCollection(seg[sel], linewidths=lw[sel], colors=color, capstyle="round"))
    if mean > 0:
        for v in sorted({nice(0.5 * mean), nice(mean), nice(2.5 * mean)}):
            scale.append(Line2D([], [], color=FORCE, lw=LINE_PER_MEAN_FORCE * v / mean,
                                label=r"$|F^n|$ = %s $k_n d$" % g(v)))
        if force.max() > WIDEST * mean:
            scale.append(Line2D([], [], color=FORCE, lw=LINE_PER_MEAN_FORCE * WIDEST,
                                label=r"$|F^n| \geq %s$ $k_n d$" % ("%.2g" % (WIDEST * mean))))
    if slides.any():
        disks.append(Line2D([], [], color=SLIDING, lw=LINE_PER_MEAN_FORCE,
                            label=r"sliding, $|F^t| = \mu |F^n|$ (%d)" % slides.sum()))
    for (u0, v0, u1, v1), periodic in (((xlo, ylo, xhi, ylo), py), ((xhi, ylo, xhi, yhi), px),
                                       ((xhi, yhi, xlo, yhi), py), ((xlo, yhi, xlo, ylo), px)):
        ax.plot([u0, u1], [v0, v1], color="k", linewidth=0.8 if periodic else 1.2,
                linestyle=(0, (4, 3)) if periodic else "-")
    ax.set_xlim(xlo - pad, xhi + pad)
    ax.set_ylim(ylo - pad, yhi + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.text(0.5, 1 - 0.04 / height, "\n".join(l for l in lines if l), ha="center", va="top",
             fontsize=FONT)
    for row, items in enumerate((disks, scale)):  # one row each, the disks above
        if items:
            fig.legend(handles=items, loc="lower center", bbox_to_anchor=(0.5, (0.24 - 0.22 * row) / height),
                       ncol=len(items), fontsize=FONT, frameon=False, handlelength=2.0, columnspacing=1.0,
                       borderaxespad=0, borderpad=0, handletextpad=0.5)
    # the text chunk Software marks the picture as jamdem's, which a later run may replace
    fig.savefig(png_path, metadata={"Software": "jamdem (plot_packing.py)"})


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
