#!/usr/bin/python3
"""Plots particle-steps per second of the whole step by backend, threads and N from a
Google Benchmark JSON file written by jamdem_bench (--benchmark_out=FILE.json).

    /usr/bin/python3 bench/plot_performance.py build/bench_results.json docs/performance.png

Where repetitions were run, the rate is N / (minimum real time per call): the least
disturbed run on a shared machine. (Google Benchmark's "min" aggregate of a rate counter is
the *lowest* rate, so the rate is recomputed from the "min" of the time.) Else the single
run. Prints the table it plots.
"""
import json
import re
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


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
    for (name, threads, n), rate in sorted(best.items()):
        series[f"{name}, {threads} thread{'s' if threads > 1 else ''}"].append((n, rate))
    print(f"{'backend, threads':32s} " + " ".join(f"{'N=%g' % n:>10s}" for n in sorted({k[2] for k in best})))
    for label, pts in series.items():
        print(f"{label:32s} " + " ".join(f"{r / 1e6:9.2f}M" for _, r in pts))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, pts in series.items():
        ns, rates = zip(*pts)
        ax.plot(ns, [r / 1e6 for r in rates], marker="o", label=label)
    ax.set_xscale("log")
    ax.set_xlabel("N (dense packing, phi 0.84, mu 0.4)")
    ax.set_ylabel(f"million particle-steps / s ({phase})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ctx = data.get("context", {})
    ax.set_title(f"jamdem {phase}: {ctx.get('date', '')[:10]}, {ctx.get('num_cpus', '?')} CPUs", fontsize=9)
    fig.tight_layout()
    fig.savefig(dst, dpi=120)
    print(f"wrote {dst}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], *(sys.argv[3:4]))
