#!/usr/bin/env python3
"""Markdown table of the kernel-variant benchmarks (docs/performance.md, "Kernel variants").

usage: build/bin/jamdem_bench --benchmark_filter='^variant/' --benchmark_repetitions=3 \
           --benchmark_report_aggregates_only=true --benchmark_format=json \
           --benchmark_out=variants.json
       bench/variant_table.py variants.json

One row per backend, scene and variant: particle-steps per second from the fastest
repetition (N / minimum time) at N = 1e3 and 1e5, and the gain over the general kernel
on the same scene and backend.
"""
import json
import sys

SCENES = ["mono_mu0_eta0", "mu0_eta0", "mono", "mu0"]  # longest prefix first


def main(path):
    rows, order = {}, []
    for b in json.load(open(path))["benchmarks"]:
        if b.get("aggregate_name") != "min" or not b["run_name"].startswith("variant/"):
            continue
        _, backend, threads, scene_mode, n = b["run_name"].split("/")[:5]
        scene = next(s for s in SCENES if scene_mode.startswith(s + "_"))
        key = (f"{backend}, {threads[1:]}", scene, scene_mode[len(scene) + 1:])
        if key not in rows:
            rows[key] = {}
            order.append(key)
        rows[key][int(n.split(":")[1])] = b["real_time"]  # microseconds per step
    sizes = sorted({n for r in rows.values() for n in r})
    head = "| backend, threads | scene | variant |" + "".join(
        f" N = {n:.0e}: M p-steps/s | gain |" for n in sizes)
    print(head)
    print("|---" * (3 + 2 * len(sizes)) + "|")
    scene_rank = {s: k for k, s in enumerate(["mu0", "mu0_eta0", "mono", "mono_mu0_eta0"])}
    # fixed order (the benchmarks may run interleaved): backend, scene, then the variants
    # from general to the leanest
    order.sort(key=lambda k: (k[0], scene_rank.get(k[1], 9), k[2] != "general", len(k[2])))
    for key in order:
        general = rows[(key[0], key[1], "general")]
        cells = []
        for n in sizes:
            t = rows[key].get(n)
            cells += [f"{n / t:.1f}", f"{general[n] / t:.2f}x"] if t else ["", ""]
        print(f"| {key[0]} | {key[1]} | {key[2]} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
