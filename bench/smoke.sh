#!/usr/bin/env bash
# Runs one bench script at a tiny size and checks what it printed, so that a script the
# tests never ran cannot break unseen (ctest label `bench`; the sizes and times of
# docs/performance.md come from the full runs, not from these).
#   bench/smoke.sh CASE WORKDIR      CASE: determinism | benchmarks | lammps | packing | projection
#                                          | roofline
# Environment: JAMDEM, JAMDEM_BENCH (the binaries; default build/bin/...).
set -euo pipefail
cd "$(dirname "$0")/.."
case_=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
export JAMDEM="${JAMDEM:-build/bin/jamdem}"
bench_bin="${JAMDEM_BENCH:-build/bin/jamdem_bench}"
py=/usr/bin/python3
fail() { echo "bench smoke $case_: $*" >&2; exit 1; }

case "$case_" in
  determinism)
    # every backend and thread count of the script, on 300 steps of its gas
    bench/determinism.sh driver/scenes/gas.toml --set run.steps=300 | tee "$work/out.txt"
    grep -q "^all hashes agree: [0-9a-f]\{16\}$" "$work/out.txt" || fail "no agreement line"
    [ "$(grep -c '^simd:avx2\|^scalar\|^omp ' "$work/out.txt")" -ge 3 ] || fail "too few rows"
    ;;
  benchmarks)
    # the benchmark run, the tables of docs/performance.md, the plot and the variant table
    FILTER='^(scalar|simd:avx2)/t1/step/N:1000/' REPS=1 \
      bench/run_benchmarks.sh "$work/results.json" >"$work/out.txt" 2>"$work/err.txt" ||
      { cat "$work/err.txt"; fail "run_benchmarks.sh failed"; }
    grep -q "particle-steps" "$work/out.txt" || fail "no table in the output"
    $py bench/plot_performance.py "$work/results.json" "$work/perf.png" >"$work/plot.txt"
    [ -s "$work/perf.png" ] || fail "no performance plot"
    "$bench_bin" --benchmark_filter='^variant/.*/N:1000/' --benchmark_min_time=0.01 \
      --benchmark_format=json --benchmark_out="$work/variants.json" >/dev/null
    $py bench/variant_table.py "$work/variants.json" | tee "$work/variants.md"
    grep -q "^|" "$work/variants.md" || fail "no variant table"
    ;;
  lammps)
    # both engines from one prepared state: 200 disks, 100 steps, one repeat, no waiting
    command -v lmp >/dev/null || fail "no lmp (apt-get install -y lammps; .ci/setup installs it)"
    SIZES="200:100" REPEATS=1 RELAX=50 LOAD_MAX=1000 FOREIGN_MAX=1 WAIT_BUDGET=0 WORK="$work/run" \
      JAMDEM="$JAMDEM" bench/vs_lammps.sh >"$work/out.txt" 2>&1 || { tail -30 "$work/out.txt"; fail "vs_lammps.sh failed"; }
    grep -q "jamdem simd 1 thread / LAMMPS 1 rank" "$work/run/summary.md" || fail "no ratio table"
    grep -q "jamdem / LAMMPS at step 100" "$work/run/summary.md" || fail "no kinetic-energy trace"
    ;;
  packing)
    # a job's packing as a particle file and a relax scene that check and run accept
    printf '[particles]\ncount = 60\nphi = 0.5\n[run]\nsteps = 200\n' >"$work/s.toml"
    "$JAMDEM" run "$work/s.toml" --out "$work/s.h5" --quiet
    $py bench/packing_csv.py "$work/s.h5" "$work/packing"
    "$JAMDEM" check "$work/packing.toml" >"$work/check.txt" || fail "check refused the packing scene"
    "$JAMDEM" run "$work/packing.toml" --set protocol.max_relax_steps=2000 --quiet --json >"$work/run.json" ||
      fail "run refused the packing scene"
    grep -q '"n_particles":60' "$work/run.json" || fail "the packing scene lost disks"
    ;;
  projection)
    # one task per sweep and strain rate of the smoke profile, timed, and the projection
    $py bench/paper_projection.py --profile smoke --jamdem "$JAMDEM" --work "$work/run" >"$work/out.md"
    [ "$(grep -c '^| \(curves_mu0\|curves_mu04\|moduli\) |' "$work/out.md")" -eq 12 ] || fail "not 12 task rows"
    grep -q "^profile smoke: .* on 2 workers at least" "$work/out.md" || fail "no projection line"
    ;;
  roofline)
    # the machine peaks and the simd:avx512 kernels at N = 1000, briefly, and the table
    grep -q avx512f /proc/cpuinfo || { echo "bench smoke $case_: skipped (no AVX-512F)"; exit 77; }
    kernels="forces|adams_predict_correct|adams_ahead|max_displacement|step_default"
    "$bench_bin" --benchmark_filter="^machine/|^simd:avx512/t1/($kernels)/N:1000/" \
      --benchmark_min_time=0.01 --benchmark_format=json --benchmark_out="$work/roof.json" \
      >/dev/null 2>"$work/state.txt"
    $py bench/roofline.py "$work/roof.json" --state-log "$work/state.txt" | tee "$work/roof.md"
    [ "$(grep -c '^| \(L1\|L2\|L3\|DRAM\) | [0-9]* KB |' "$work/roof.md")" -eq 4 ] ||
      fail "not 4 bandwidth rows"
    for k in forces "Adams predict" "Adams correct" "list check" step_default; do
      grep -q "^| $k.* | 1e+03 | [0-9]" "$work/roof.md" || fail "no row for $k"
    done
    ;;
  *) fail "unknown case (determinism | benchmarks | lammps | packing | projection | roofline)" ;;
esac
echo "bench smoke $case_: ok"
