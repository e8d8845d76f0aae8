#!/usr/bin/python3
"""Summarize bench/vs_lammps.sh results (results.tsv) as markdown tables.

usage: summarize.py results.tsv

Per size: median seconds over the repeats, particle-steps/s (N K / seconds), the
kinetic energy after the K steps (the same in every repeat for a deterministic run) and
the neighbour-list builds (LAMMPS counts the builds during the run, jamdem also the
first one), the largest share of the machine other processes used during a kept run
(bench/lammps/timed.py) and the number of tries; then the ratios jamdem / LAMMPS.
"""
import csv
import statistics
import sys
from collections import defaultdict


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
    by = defaultdict(list)
    for r in rows:
        by[(int(r["n"]), int(r["steps"]), r["engine"], r["config"], int(r["par"]))].append(r)
    sizes = sorted({(k[0], k[1]) for k in by})
    order = [("lammps", "default", 1), ("lammps", "default", 2)]
    for cfg in ("default", "lammps_like"):
        order += [("jamdem-scalar", cfg, 1), ("jamdem-simd", cfg, 1), ("jamdem-omp-simd", cfg, 2)]
    label = {
        ("lammps", "default"): "LAMMPS",
        ("jamdem-scalar", "default"): "jamdem scalar (adams, literal, d/2)",
        ("jamdem-simd", "default"): "jamdem simd (adams, literal, d/2)",
        ("jamdem-omp-simd", "default"): "jamdem omp-simd (adams, literal, d/2)",
        ("jamdem-scalar", "lammps_like"): "jamdem scalar (verlet, truncate, contact_point)",
        ("jamdem-simd", "lammps_like"): "jamdem simd (verlet, truncate, contact_point)",
        ("jamdem-omp-simd", "lammps_like"): "jamdem omp-simd (verlet, truncate, contact_point)",
    }
    for n, k in sizes:
        print(f"\n### N = {n}, K = {k} steps (median of the repeats)\n")
        print("| engine | ranks or threads | repeats | median s | min s | max s | M particle-steps/s "
              "| KE after K steps | list builds | others' share (max) | runs incl. retries |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        psps = {}
        for eng, cfg, par in order:
            rs = by.get((n, k, eng, cfg, par))
            if not rs:
                continue
            secs = [float(r["seconds"]) for r in rs]
            med = statistics.median(secs)
            psps[(eng, cfg, par)] = n * k / med
            kes = sorted({r["ke"] for r in rs})
            ke = f"{float(kes[0]):.6g}" + ("" if len(kes) == 1 else f" (differs: {len(kes)} values)")
            others = max(float(r["others"]) for r in rs)
            tries = sum(int(r["tries"]) for r in rs)
            print(f"| {label[(eng, cfg)]} | {par} | {len(rs)} | {med:.4g} | {min(secs):.4g} | "
                  f"{max(secs):.4g} | {n * k / med / 1e6:.2f} | {ke} | {rs[0]['builds']} | "
                  f"{others:.2f} | {tries} |")
        print("\n| ratio (particle-steps/s) | default scene | LAMMPS-like options |")
        print("|---|---|---|")
        for name, jam, lam in (
                ("jamdem simd 1 thread / LAMMPS 1 rank", ("jamdem-simd", 1), ("lammps", "default", 1)),
                ("jamdem omp-simd 2 threads / LAMMPS 2 ranks", ("jamdem-omp-simd", 2),
                 ("lammps", "default", 2)),
                ("jamdem scalar 1 thread / LAMMPS 1 rank", ("jamdem-scalar", 1), ("lammps", "default", 1))):
            cells = []
            for cfg in ("default", "lammps_like"):
                a, b = psps.get((jam[0], cfg, jam[1])), psps.get(lam)
                cells.append(f"{a / b:.2f}" if a and b else "n/a")
            print(f"| {name} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
