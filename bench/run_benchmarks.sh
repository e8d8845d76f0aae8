#!/usr/bin/env bash
# Runs jamdem_bench the way docs/performance.md reports it, then prints the machine and the
# tables of that page from the results.
#   bench/run_benchmarks.sh [results.json]      (default build/bench_results.json)
# Environment: JAMDEM_BENCH (the binary, default build/bin/jamdem_bench), REPS (repetitions, default 5), FILTER (a --benchmark_filter regex),
#   STAT (min | median: the aggregate the tables use, default min),
#   RUN=0 (skip the benchmark run, format an existing results file),
#   PROFILE=1 (also sample scalar/step with perf at each N: the share of each function).
# docs/performance.md (scalar only): FILTER='^(scalar|ref|history)/' REPS=3 PROFILE=1
# Repetitions are randomly interleaved across benchmarks, so that load from other processes
# on a shared machine spreads over all rows alike rather than over a few.
# The binary is copied first, so a concurrent rebuild of build/ cannot change it mid-run.
# Needs a Release build in build/ (.ci/setup).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/bench_results.json}
reps=${REPS:-5}
bench_bin=${JAMDEM_BENCH:-build/bin/jamdem_bench}  # its build folder is two levels up
build=$(dirname "$(dirname "$bench_bin")")

if [ "${RUN:-1}" = 1 ] || [ "${PROFILE:-0}" = 1 ]; then
  grep -q "CMAKE_BUILD_TYPE:STRING=Release" "$build/CMakeCache.txt" ||
    { echo "run_benchmarks: $build is not a Release build" >&2; exit 1; }
  echo "## machine"
  echo "date: $(date -u '+%Y-%m-%d %H:%M:%S UTC')"
  lscpu | grep -E "^(Model name|CPU\(s\)|Thread\(s\) per core|Core\(s\) per socket|Socket\(s\)|L1d cache|L2 cache|L3 cache)"
  echo "compiler: $(c++ --version | head -1)"
  echo "flags: $(grep -E "^CMAKE_CXX_FLAGS_RELEASE:" "$build/CMakeCache.txt" | cut -d= -f2- || true) (+ -ffp-contract=off -fno-fast-math)"
  echo "engine: commit $(git rev-parse --short HEAD 2>/dev/null || echo '?'), local changes in" \
    "kernels/ backends/ driver/: $(git status --porcelain -- kernels backends driver 2>/dev/null | wc -l) files"
  bin=$(mktemp /tmp/jamdem_bench.XXXXXX)
  trap 'rm -f "$bin" "$bin.perf" "$bin.txt"' EXIT
  cp "$bench_bin" "$bin"
  chmod u+x "$bin"
fi

if [ "${RUN:-1}" = 1 ]; then
  echo "load before the run: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
  "$bin" --benchmark_repetitions="$reps" --benchmark_report_aggregates_only=true \
    --benchmark_enable_random_interleaving=true \
    --benchmark_out="$out" --benchmark_out_format=json ${FILTER:+--benchmark_filter="$FILTER"}
  echo "load after the run: $(cut -d' ' -f1-3 /proc/loadavg)"
fi

if [ "${PROFILE:-0}" = 1 ]; then
  for n in 1000 10000 100000; do
    echo
    echo "## perf profile of scalar/step/N:$n (self time per function, top 8;" \
      "load $(cut -d' ' -f1 /proc/loadavg))"
    perf record -q -o "$bin.perf" "$bin" --benchmark_filter="^scalar/step/N:$n/" \
      --benchmark_min_time=3 >/dev/null 2>&1
    perf report -i "$bin.perf" --no-children --sort sym --stdio >"$bin.txt" 2>/dev/null
    grep -E '^ +[0-9.]+%' "$bin.txt" | sed -n 1,8p
    rm -f "$bin.perf" "$bin.txt"
  done
fi

[ -f "$out" ] || exit 0
/usr/bin/python3 - "$out" "${STAT:-min}" <<'EOF'
import json, sys, re
from collections import defaultdict

data = json.load(open(sys.argv[1]))
stat = sys.argv[2]
med = {}
counters = {}  # counters (builds per step, contacts) always from the median
for b in data["benchmarks"]:
    m = re.match(r"(.+)/N:(\d+)", b.get("run_name", b["name"]))
    if m and b.get("aggregate_name", "median") == "median":
        counters[(m.group(1), int(m.group(2)))] = b
    if b.get("aggregate_name", stat) != stat:
        continue
    m = re.match(r"(.+)/N:(\d+)", b["run_name"] if "run_name" in b else b["name"])
    if not m:
        continue
    scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b["time_unit"]]
    med[(m.group(1), int(m.group(2)))] = dict(b, t_us=b["real_time"] * scale)

sizes = sorted({n for _, n in med})
# Rows in registration order (the run interleaves them at random): backend phases, then the
# reference kernels, then the history benchmarks.
PHASES = ["step", "step_verlet", "rebuild", "forces", "adams_predict_correct", "verlet_kicks",
          "max_displacement"]
KERNELS = ["cell_grid_build", "reorder_by_cell", "collect_history", "build_pairs", "build_pairs_8_states",
           "restore_history", "zero_forces", "pair_forces", "wall_forces", "contact_forces",
           "adams_predict", "adams_correct", "adams_predict_literal_m3",
           "adams_correct_literal_m3", "verlet_kick_drift", "verlet_kick", "max_displacement"]
def rank(k):
    group, _, rest = k.partition("/")
    if group == "ref":
        return (1, "", KERNELS.index(rest) if rest in KERNELS else 99, rest)
    if group == "history":
        return (2, "", 0, rest)
    return (0, group, PHASES.index(rest) if rest in PHASES else 99, rest)
names = sorted({k for k, _ in med}, key=rank)

def fmt_t(us):
    return f"{us/1e3:.2f} ms" if us >= 1e3 else (f"{us:.1f} us" if us >= 1 else f"{us*1e3:.0f} ns")

print(f"\n## time per call ({stat} of the repetitions) | ns per particle | particle-steps/s (N / time)")
print("| benchmark | " + " | ".join(f"N = {n}" for n in sizes) + " |")
print("|---|" + "---|" * len(sizes))
for k in names:
    cells = []
    for n in sizes:
        b = med.get((k, n))
        if b is None:
            cells.append("")
            continue
        ps = n / (b["t_us"] * 1e-6)
        cells.append(f"{fmt_t(b['t_us'])} / {b['t_us']*1e3/n:.1f} ns / {ps/1e6:.2f} M")
    print(f"| {k} | " + " | ".join(cells) + " |")

print(f"\n## where a scalar Adams step goes (fractions of scalar/step, {stat} times)")
print("| part | " + " | ".join(f"N = {n}" for n in sizes) + " |")
print("|---|" + "---|" * len(sizes))
rows = defaultdict(list)
for n in sizes:
    step = med.get(("scalar/step", n))
    if step is None:
        continue
    T = step["t_us"]
    bps = counters[("scalar/step", n)].get("list_builds_per_step", 0.0)
    g = lambda k: med[(k, n)]["t_us"] if (k, n) in med else float("nan")
    parts = [
        ("adams_predict", g("ref/adams_predict")),
        ("max_displacement (list check)", g("ref/max_displacement")),
        (f"rebuild x builds/step", g("scalar/rebuild") * bps),
        ("zero_forces", g("ref/zero_forces")),
        ("pair_forces", g("ref/pair_forces")),
        ("wall_forces", g("ref/wall_forces")),
        ("adams_correct", g("ref/adams_correct")),
    ]
    acc = 0.0
    for name, t in parts:
        rows[name].append(f"{100*t/T:.1f} %")
        acc += t
    rows["rest (step minus the parts)"].append(f"{100*(T-acc)/T:.1f} %")
    rows["step time"].append(fmt_t(T))
    rows["list builds per step (measured)"].append(f"{bps:.4f}")
for name, cells in rows.items():
    print(f"| {name} | " + " | ".join(cells) + " |")

print(f"\n## history design: (a) u^t beside the list vs (b) hash lookup every step ({stat} times)")
print("| N | contacts | (b) lookups per step | (b) / Adams step | (b) / Verlet step | (a) migration per build | break-even builds interval (a)/(b) | measured steps per build | (a) amortised / (b) |")
print("|---|---|---|---|---|---|---|---|---|")
for n in sizes:
    try:
        lb = med[("history/b_lookup_per_step", n)]
        ma = med[("history/a_migrate_per_build", n)]
        st = med[("scalar/step", n)]
        sv = med[("scalar/step_verlet", n)]
    except KeyError:
        continue
    bps = counters[("scalar/step", n)].get("list_builds_per_step", 0.0)
    spb = (1.0 / bps) if bps > 0 else float("inf")
    amort = ma["t_us"] * bps
    print(f"| {n} | {counters[('history/b_lookup_per_step', n)]['contacts']:.0f} | {fmt_t(lb['t_us'])} | {100*lb['t_us']/st['t_us']:.1f} % | "
          f"{100*lb['t_us']/sv['t_us']:.1f} % | {fmt_t(ma['t_us'])} | {ma['t_us']/lb['t_us']:.1f} steps | "
          f"{spb:.0f} | {amort/lb['t_us']:.3f} |")

print(f"\n## spread of the headline rows (time per call over the repetitions)")
print("| benchmark | N | min | median | mean | cv |")
print("|---|---|---|---|---|---|")
allagg = defaultdict(dict)
for b in data["benchmarks"]:
    m = re.match(r"(.+)/N:(\d+)", b.get("run_name", b["name"]))
    if m and "aggregate_name" in b:
        allagg[(m.group(1), int(m.group(2)))][b["aggregate_name"]] = b
for k in ["scalar/step", "scalar/step_verlet", "scalar/forces", "scalar/adams_predict_correct", "scalar/rebuild"]:
    for n in sizes:
        a = allagg.get((k, n))
        if not a or "cv" not in a or "min" not in a:
            continue
        sc = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[a["median"]["time_unit"]]
        print(f"| {k} | {n} | {fmt_t(a['min']['real_time']*sc)} | {fmt_t(a['median']['real_time']*sc)} | "
              f"{fmt_t(a['mean']['real_time']*sc)} | {100*a['cv']['real_time']:.1f} % |")
EOF
