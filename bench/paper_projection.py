#!/usr/bin/python3
"""How long a profile of `jamdem figures` takes, from measured task times.

    /usr/bin/python3 bench/paper_projection.py [--profile paper] [--jamdem build/bin/jamdem]
        [--work DIR] [--rates 1e-06,3.16e-06] [--workers 2] [--backend simd]

Writes the profile's sweeps (`jamdem figures --dry-run`), then runs one task of each sweep
at each strain rate (sample 0, the first value of every other grid axis) with the backend
and one thread, as a sweep worker runs it, and times it. A sweep's tasks at one rate differ
only in seed and slip rule, so each is taken to cost what its measured one did. The
projection is the sum over every task of the profile divided by the workers (two tasks at a
time on two cores), next to the projection `figures` prints from a dense packing's
throughput. Prints a Markdown table (docs/results.md, "Paper profile: measured task times").
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time
import tomllib


def sh(argv, **kw):
    return subprocess.run(argv, check=True, capture_output=True, text=True, **kw)


def fmt_s(s):
    return f"{s:.1f} s" if s < 10 else f"{s:.0f} s" if s < 120 else (f"{s / 60:.1f} min" if s < 7200 else f"{s / 3600:.2f} h")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--jamdem", default="build/bin/jamdem")
    ap.add_argument("--work", default=None)
    ap.add_argument("--rates", default="", help="only these strain rates (comma-separated, as in the grid)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backend", default="simd")
    a = ap.parse_args()
    a.jamdem = os.path.abspath(a.jamdem)
    work = a.work or f"/tmp/paper_projection.{os.getpid()}"
    os.makedirs(work, exist_ok=True)
    scenes = os.path.join(work, "scenes")
    dry = sh([a.jamdem, "figures", "--profile", a.profile, "--out", scenes, "--dry-run"]).stdout
    figures_line = next((l.strip() for l in dry.splitlines() if "projected run time" in l), "")
    only = {float(r) for r in a.rates.split(",") if r}
    rows, total_cpu, longest = [], 0.0, 0.0
    for name in ("curves_mu0", "curves_mu04", "moduli"):
        with open(os.path.join(scenes, name + ".toml"), "rb") as f:
            sweep = tomllib.load(f)
        scene = os.path.join(scenes, sweep["sweep"]["scene"])
        samples = int(sweep["sweep"].get("samples", 1))
        fixed = [f"{k}={json.dumps(v)}" for k, v in sweep.get("set", {}).items()]
        grid = sweep.get("grid", {})
        rates = grid.get("protocol.strain_rate", [])
        others = {k: v for k, v in grid.items() if k != "protocol.strain_rate"}
        per_rate = samples * math.prod(len(v) for v in others.values())
        fixed += [f"{k}={json.dumps(v[0])}" for k, v in others.items()]
        for r in rates:
            if only and r not in only:
                continue
            argv = [a.jamdem, "run", scene, "--backend", a.backend, "--threads", "1", "--png", "", "--quiet", "--json",
                    "--set", f"protocol.strain_rate={r}"]
            for s in fixed:
                argv += ["--set", s]
            t0 = time.monotonic()
            out = sh(argv, cwd=work).stdout
            wall = time.monotonic() - t0
            j = json.loads(out.strip().splitlines()[-1])
            cpu = j["wall_seconds"] * per_rate
            total_cpu += cpu
            longest = max(longest, j["wall_seconds"])
            rows.append((name, r, j["wall_seconds"], wall, j["steps_total"], j["particle_steps_per_second"], per_rate, cpu))
            print(f"{name} rate {r}: {j['wall_seconds']:.1f} s, {j['steps_total']} steps", file=sys.stderr)
    print(f"| sweep | strain rate | task wall s | steps (all, forks too) | particle-steps/s | tasks | their CPU time |")
    print("|---|---|---|---|---|---|---|")
    for name, r, w, _, steps, rate, n, cpu in rows:
        print(f"| {name} | {r:g} | {w:.1f} | {steps:.3g} | {rate:.3g} | {n} | {fmt_s(cpu)} |")
    wall = max(total_cpu / a.workers, longest)
    print()
    print(f"profile {a.profile}: {fmt_s(total_cpu)} of task time; on {a.workers} workers at least {fmt_s(wall)}"
          f" (the sum over {a.workers}, or the longest task)")
    print(f"figures' own projection: {figures_line}")


if __name__ == "__main__":
    main()
