#!/usr/bin/python3
"""Plots particle-steps per second of the whole step by backend, threads and N from a
Google Benchmark JSON file written by jamdem_bench (--benchmark_out=FILE.json).

    /usr/bin/python3 bench/plot_performance.py build/bench_results.json docs/performance.png

Where repetitions were run, the rate is N / (minimum real time per call): the least
disturbed run on a shared machine. (Google Benchmark's "min" aggregate of a rate counter is
the *lowest* rate, so the rate is recomputed from the "min" of the time.) Else the single
run. Prints the table it plots.

Drawn to be printed (driver/studies/jamdem_style.py): one colour per backend, solid for one
thread and dashed for two, the legend beside the axes (never over the data), no title (the
caption, with the date and machine, is in docs/performance.md).
"""
import json
import os
import re
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "driver", "studies"))
from jamdem_style import DPI, WIDTH  # noqa: E402  (print sizes, rcParams)


def main(src, dst, phase="step"):
    data = json.load(open(src))
    best = {}
    for b in data["benchmarks"]:
        m = re.match(r"^([^/]+)/t(\d+)/([^/]+)/N:(\d+)", b["name"])
        if not m or m.group(3) != phase:
            continue
        agg = b.get("aggregate_name", "")
        if agg not in ("", "min"):
            continue
        key = (m.group(1), int(m.group(2)), int(m.group(4)))
        rate = b.get("particle_steps_per_second")
        if rate is None:
            continue
        if agg == "min":  # from the fastest call; real_time is in b["time_unit"]
            unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b.get("time_unit", "ns")]
            rate = int(m.group(4)) / (b["real_time"] * unit)
        if agg == "min" or key not in best:
            best[key] = rate
    series = defaultdict(list)
    style = {}
    backends = sorted({k[0] for k in best})
    for (name, threads, n), rate in sorted(best.items()):
        label = f"{name}, {threads} thread{'s' if threads > 1 else ''}"
        series[label].append((n, rate))
        style[label] = dict(color=f"C{backends.index(name) % 10}", ls="-" if threads == 1 else "--",
                            marker="o" if threads == 1 else "s")
    print(f"{'backend, threads':32s} " + " ".join(f"{'N=%g' % n:>10s}" for n in sorted({k[2] for k in best})))
    for label, pts in series.items():
        print(f"{label:32s} " + " ".join(f"{r / 1e6:9.2f}M" for _, r in pts))
    fig, ax = plt.subplots(figsize=(WIDTH, 3.8), layout="constrained")
    for label, pts in series.items():
        ns, rates = zip(*pts)
        ax.plot(ns, [r / 1e6 for r in rates], ms=4, lw=1.2, label=label, **style[label])
    ax.set_xscale("log")
    ax.set_xlabel(r"$N$ (dense packing, $\phi$ = 0.84, $\mu$ = 0.4)")
    ax.set_ylabel(f"million particle-steps / s ({phase})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.savefig(dst, dpi=DPI, metadata={"Software": "jamdem (bench/plot_performance.py)"})
    print(f"wrote {dst}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], *(sys.argv[3:4]))
