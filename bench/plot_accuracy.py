#!/usr/bin/python3
"""Plots of `jamdem accuracy` (docs/accuracy.md): error against wall time, log-log, one
curve per integrator, one PNG per problem; and the trajectory horizon.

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

PROBLEMS = [
    ("collisions.csv", "e_err_max", "worst relative error of the restitution",
     "(a) binary collisions vs closed form"),
    ("trajectory.csv", "err_rms", "RMS position error at the horizon",
     "(b) dense 1000-disk trajectory vs reference (32 x finer dt)"),
    ("pressure.csv", "bias", "|bias| of the relaxed wall pressure",
     "(c) relaxed pressure at fixed phi vs reference"),
]


WRITER = "jamdem accuracy (bench/plot_accuracy.py)"  # the PNGs' text chunk Software


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def save(fig, out):
    """fig as the PNG out: written at out.partial, flushed, renamed over out."""
    put_file(out, lambda f: fig.savefig(f, format="png", dpi=120, metadata={"Software": WRITER}), binary=True)
    plt.close(fig)


def finite(x):
    try:
        v = float(x)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def plot_problem(d, name, col, ylabel, title):
    path = os.path.join(d, name)
    if not os.path.exists(path):
        return None
    data = rows(path)
    fig, ax = plt.subplots(figsize=(7, 5))
    methods = []
    for r in data:
        if r["method"] not in methods:
            methods.append(r["method"])
    for m in methods:
        pts = []
        for r in data:
            if r["method"] != m or r["status"] != "ok":
                continue
            y, x = finite(r[col]), finite(r["seconds"])
            if y is None or x is None or x <= 0:
                continue
            pts.append((x, abs(y), float(r["dt"])))
        if not pts:
            continue
        pts.sort(key=lambda p: -p[2])  # along the curve: from the largest dt to the smallest
        line, = ax.plot([p[0] for p in pts], [max(p[1], 1e-16) for p in pts], "o-", label=m)
        # the largest dt of each curve, labelled
        big = max(pts, key=lambda p: p[2])
        ax.annotate("dt %.3g" % big[2], (big[0], max(big[1], 1e-16)), fontsize=7,
                    color=line.get_color(), textcoords="offset points", xytext=(4, 4))
    if name == "pressure.csv" and data and finite(data[0]["ref_se"]):
        ax.axhline(finite(data[0]["ref_se"]), color="grey", ls="--",
                   label="ensemble noise (SE of p)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("run time [s] (one thread: CPU time = wall time on an idle core)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    out = os.path.join(d, name.replace(".csv", ".png"))
    fig.tight_layout()
    save(fig, out)
    return out


def plot_horizon(d):
    path = os.path.join(d, "horizon.csv")
    if not os.path.exists(path):
        return None
    data = rows(path)
    t = [float(r["time"]) for r in data]
    a = [max(float(r["amplification"]), 1e-3) for r in data]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy(t, a, "o-")
    ax.axhline(1e3, color="grey", ls="--", label="limit 1e3")
    ax.set_xlabel("time")
    ax.set_ylabel("amplification of a 1e-13 displacement")
    ax.set_title("(b) horizon: chaos in the dense packing", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    out = os.path.join(d, "horizon.png")
    fig.tight_layout()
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
