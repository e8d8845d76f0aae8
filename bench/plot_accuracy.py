#!/usr/bin/python3
"""Plots of `jamdem accuracy` (docs/accuracy.md): error against run time, log-log, one
curve per integrator (its dt range in the legend, open markers above the method's
stability limit), one PNG per problem; and the trajectory horizon with its limit. Drawn to
be printed (driver/studies/jamdem_style.py): no titles, the captions are in
docs/accuracy.md.

Usage: /usr/bin/python3 bench/plot_accuracy.py DIR   (DIR holds the CSV tables)
Needs Debian's python3-matplotlib (import under /usr/bin/python3).

The tables begin with a comment line (`# written by jamdem accuracy ...`), which is skipped.
Each PNG is written at a temporary name beside it and renamed over the old one, with the
text chunk Software naming jamdem, so that `jamdem accuracy` replaces it on a later call and
leaves another program's picture alone (docs/reliability.md).
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "driver", "studies"))
from jamdem_files import put_file  # noqa: E402
from jamdem_style import DPI, WIDTH, log_ticks  # noqa: E402  (print sizes, rcParams)

PROBLEMS = [  # table, column, axis label (units of docs/model.md)
    ("collisions.csv", "e_err_max", "worst relative error of the restitution $e$"),
    ("trajectory.csv", "err_rms", "RMS position error at the horizon [$d$]"),
    ("pressure.csv", "bias", "|bias| of the relaxed wall pressure [$k_n$]"),
]
# The horizon is the last sample time at which the amplification of a 1e-13 displacement
# is at most this (driver/studies/accuracy_packings.cpp, kHorizonAmplification; a test
# compares the two).
HORIZON_AMPLIFICATION = 10


WRITER = "jamdem accuracy (bench/plot_accuracy.py)"  # the PNGs' text chunk Software


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def save(fig, out):
    """fig as the PNG out: written at out.partial, flushed, renamed over out."""
    put_file(out, lambda f: fig.savefig(f, format="png", dpi=DPI, metadata={"Software": WRITER}), binary=True)
    plt.close(fig)


def finite(x):
    try:
        v = float(x)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def plot_problem(d, name, col, ylabel):
    path = os.path.join(d, name)
    if not os.path.exists(path):
        return None
    data = rows(path)
    fig, ax = plt.subplots(figsize=(WIDTH, 4.4), layout="constrained")
    methods = []
    for r in data:
        if r["method"] not in methods:
            methods.append(r["method"])
    for k, m in enumerate(methods):
        pts = []
        for r in data:
            if r["method"] != m or r["status"] != "ok":
                continue
            y, x = finite(r[col]), finite(r["seconds"])
            if y is None or x is None or x <= 0:
                continue
            over = finite(r.get("dt_over_limit", "")) or 0.0
            pts.append((x, abs(y), float(r["dt"]), over > 1))
        if not pts:
            continue
        pts.sort(key=lambda p: -p[2])  # along the curve: from the largest dt to the smallest
        xs, ys = [p[0] for p in pts], [max(p[1], 1e-16) for p in pts]
        # the dt range in the legend (labels at the points collide where curves meet)
        line, = ax.plot(xs, ys, "o-", ms=4, lw=1, color=f"C{k % 10}",
                        label=r"%s, $\Delta t$ = %.2g .. %.3g" % (m, pts[-1][2], pts[0][2]))
        above = [(x, y) for (x, y, p) in zip(xs, ys, pts) if p[3]]
        if above:  # above the method's stability limit: open markers
            ax.plot(*zip(*above), "o", ms=4, mfc="white", mec=line.get_color(), label="_above")
    if any(l.get_label() == "_above" for l in ax.get_lines()):
        ax.plot([], [], "o", ms=4, mfc="white", mec="0.3", label=r"open: $\Delta t$ above the method's limit")
    if name == "pressure.csv" and data and finite(data[0]["ref_se"]):
        ax.axhline(finite(data[0]["ref_se"]), color="grey", ls="--",
                   label="ensemble noise (SE of $p$)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("run time [s] (CPU time of one thread)")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    log_ticks(ax.xaxis)
    # beside the axes: with six curves crossing, no corner inside is free of data
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    out = os.path.join(d, name.replace(".csv", ".png"))
    save(fig, out)
    return out


def plot_horizon(d):
    path = os.path.join(d, "horizon.csv")
    if not os.path.exists(path):
        return None
    data = rows(path)
    t = [float(r["time"]) for r in data]
    a = [max(float(r["amplification"]), 1e-3) for r in data]
    fig, ax = plt.subplots(figsize=(WIDTH, 3.6), layout="constrained")
    ax.semilogy(t, a, "o-", ms=3, lw=1, label="max $|\\Delta r|$ / $10^{-13}$")
    ax.axhline(HORIZON_AMPLIFICATION, color="grey", ls="--",
               label="limit %g: the horizon $T$ is the last time below it" % HORIZON_AMPLIFICATION)
    # the horizon as the study takes it: the last sample before the first one above the limit
    horizon = None
    for tt, aa in zip(t, a):
        if aa > HORIZON_AMPLIFICATION:
            break
        horizon = tt
    if horizon is not None:
        ax.axvline(horizon, color="k", ls=":", lw=0.8, label="$T$ = %g" % horizon)
    ax.set_xlabel(r"time [$\sqrt{\rho d^2 / k_n}$]")
    ax.set_ylabel("amplification of a $10^{-13}$ displacement")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower right")
    out = os.path.join(d, "horizon.png")
    save(fig, out)
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    made = [plot_problem(d, *p) for p in PROBLEMS] + [plot_horizon(d)]
    for m in made:
        if m:
            print("wrote", m)


if __name__ == "__main__":
    main()
