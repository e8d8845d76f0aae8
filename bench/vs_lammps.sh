#!/usr/bin/env bash
# jamdem vs LAMMPS on the same dense state (docs/lammps.md).
#
# For each size N: jamdem relaxes a shuffled-lattice start (phi 0.84, mu 0.4, the paper's
# law) for RELAX steps and writes state.h5; bench/lammps/convert.py turns /state into a
# LAMMPS data file and a jamdem CSV + scene; then both engines run K steps from that same
# state, REPEATS times, interleaved:
#   LAMMPS 1 rank, LAMMPS 2 ranks (mpirun; the Debian lmp is MPI-only, no OPENMP package),
#   jamdem scalar 1 thread, simd 1 thread, omp-simd 2 threads, each with the engine's
#   default scene (Adams, slip literal, torque arm d/2) and with the LAMMPS-like options
#   (integrator verlet, slip truncate, torque_arm contact_point).
# Times: LAMMPS's "Loop time", jamdem's JSON wall_seconds (both exclude setup); the table
# gives the median over the repeats in particle-steps/s, and the ratios jamdem/LAMMPS.
# Then, untimed, bench/lammps/ke_trace.py: the kinetic energy every K/10 steps in LAMMPS
# and in jamdem with five option sets. Everything lands in WORK (summary.md, results.tsv).
# Load: before each repeat it waits for the 1-minute load to drop below LOAD_MAX; every run
# is wrapped in bench/lammps/timed.py, which measures the CPU time other processes used
# meanwhile ("others' share" of the machine); a run with a share above FOREIGN_MAX is
# repeated after a pause (up to RETRIES tries). Waiting stops once WAIT_BUDGET seconds of
# waiting are spent; the share of every kept run is in the table. OpenMP threads that
# spin-wait (OMP_WAIT_POLICY=active) are very sensitive to a busy machine.
#
# usage: bench/vs_lammps.sh            (environment overrides below)
#   JAMDEM=build/bin/jamdem LMP=lmp WORK=<new temp dir> SIZES="1000:20000 100000:300"
#   REPEATS=3 RELAX=300 LOAD_MAX=1.2 FOREIGN_MAX=0.1 RETRIES=3 WAIT_BUDGET=900
#   RUN_TIMEOUT=300 SKIP_CHECK=0
# Needs: lmp with GRANULAR (apt-get install lammps), mpirun for 2 ranks, /usr/bin/python3
# with h5py and numpy (.ci/setup installs python3-h5py).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
HERE="$ROOT/bench/lammps"
JAMDEM="${JAMDEM:-$ROOT/build/bin/jamdem}"
LMP="${LMP:-lmp}"
SIZES="${SIZES:-1000:20000 100000:300}"
REPEATS="${REPEATS:-3}"
RELAX="${RELAX:-300}"
LOAD_MAX="${LOAD_MAX:-1.2}"
FOREIGN_MAX="${FOREIGN_MAX:-0.1}"
RETRIES="${RETRIES:-3}"
WAIT_BUDGET="${WAIT_BUDGET:-900}"
RUN_TIMEOUT="${RUN_TIMEOUT:-300}"
SKIP_CHECK="${SKIP_CHECK:-0}"
PY=/usr/bin/python3
WORK="${WORK:-$(mktemp -d /tmp/vs_lammps.XXXXXX)}"
mkdir -p "$WORK"

die() { echo "vs_lammps: $*" >&2; exit 1; }
[ -x "$JAMDEM" ] || die "no jamdem binary at $JAMDEM (run .ci/setup)"
command -v "$LMP" >/dev/null || die "no $LMP (apt-get install -y lammps)"
LMP_HELP="$("$LMP" -h)"
grep -q "GRANULAR" <<<"$LMP_HELP" || die "$LMP lacks the GRANULAR package"
"$PY" -c "import h5py, numpy" 2>/dev/null || die "$PY lacks h5py/numpy (apt-get install python3-h5py)"
MPIRUN=()
if command -v mpirun >/dev/null; then
  MPIRUN=(mpirun --allow-run-as-root --oversubscribe)
else
  echo "vs_lammps: no mpirun: LAMMPS runs on 1 rank only" >&2
fi

# A private copy of the binary: others may rebuild build/ while this runs.
cp "$JAMDEM" "$WORK/jamdem"
J="$WORK/jamdem"
RES="$WORK/results.tsv"
printf "n\tsteps\tengine\tconfig\tpar\trep\tseconds\tke\tbuilds\tload\tothers\ttries\n" >"$RES"

load1() { cut -d' ' -f1 /proc/loadavg; }
WAITED=0
pause() {  # seconds reason
  if [ "$WAITED" -ge "$WAIT_BUDGET" ]; then return 1; fi
  echo "vs_lammps: $2: waiting $1 s ($(uptime | sed 's/.*load/load/'))" >&2
  sleep "$1"
  WAITED=$((WAITED + $1))
}
wait_for_load() {
  while awk -v l="$(load1)" -v m="$LOAD_MAX" 'BEGIN{exit !(l > m)}'; do
    pause 30 "load $(load1) > $LOAD_MAX" || {
      echo "vs_lammps: wait budget spent, timing at load $(load1)" >&2; return; }
  done
}
# measure LOG CMD...: runs CMD under timed.py (and timeout), retrying while others used
# more than FOREIGN_MAX of the machine; sets SHARE and TRIES.
measure() {
  local log=$1 line rc
  shift
  TRIES=0
  while :; do
    TRIES=$((TRIES + 1))
    line=$("$PY" "$HERE/timed.py" "$log" timeout "$RUN_TIMEOUT" "$@")
    rc=${line%% *}
    SHARE=$(cut -d' ' -f5 <<<"$line")
    if [ "$rc" != 0 ] && [ "$rc" != 124 ]; then tail -20 "$log" >&2; die "failed ($rc): $*"; fi
    if [ "$rc" = 0 ] && awk -v s="$SHARE" -v m="$FOREIGN_MAX" 'BEGIN{exit !(s <= m)}'; then return; fi
    [ "$TRIES" -lt "$RETRIES" ] && pause 20 "others used $SHARE of the machine during $(basename "$log")" \
      || break
  done
  [ "$rc" = 0 ] || die "timed out after ${RUN_TIMEOUT}s: $* (see $log)"
}

{
  echo "date:    $(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "cpu:     $(lscpu | grep -m1 'Model name' | sed 's/  */ /g'), $(nproc) CPUs"
  echo "lammps:  $(grep -m1 'Large-scale' <<<"$LMP_HELP" | sed 's/.*Simulator - //'), $(grep -m1 '^MPI v' <<<"$LMP_HELP")"
  echo "jamdem:  $("$J" --help | head -1 | cut -d: -f1), git $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo '?'),"\
       "binary sha256 $(sha256sum "$J" | cut -c1-12) (built $(date -u -r "$JAMDEM" '+%H:%M UTC'))"
  echo "tree:    tracked files modified: $(git -C "$ROOT" status --porcelain --untracked-files=no 2>/dev/null |
                                          awk '{print $2}' | tr '\n' ' ')"
  echo "launch:  LAMMPS ${MPIRUN[*]:-(no mpirun)} -np P lmp; jamdem with OMP_WAIT_POLICY=active"
  echo "work:    $WORK"
} | tee "$WORK/header.txt"

if [ "$SKIP_CHECK" != 1 ]; then
  "$PY" "$HERE/check_law.py" "$J" "$LMP" "$WORK/check" | tee "$WORK/check.txt"
fi

lammps_run() {  # dir steps ranks rep
  local d=$1 k=$2 np=$3 rep=$4 log
  log="$d/lammps_np${np}_r${rep}.log"
  # shellcheck disable=SC1091
  . "$d/conv/box.sh"
  local cmd=("$LMP" -in "$HERE/in.jamdem" -log none -var data "$d/conv/state.data" -var steps "$k"
             -var xlo "$XLO" -var xhi "$XHI" -var ylo "$YLO" -var yhi "$YHI")
  if [ ${#MPIRUN[@]} -gt 0 ]; then cmd=("${MPIRUN[@]}" -np "$np" "${cmd[@]}"); fi
  OMP_NUM_THREADS=1 measure "$log" "${cmd[@]}"
  local secs ke builds
  secs=$(awk '/^Loop time of/{print $4}' "$log")
  ke=$(awk '/^JAMDEM_KE/{print $2}' "$log")
  builds=$(awk '/^Neighbor list builds/{print $5}' "$log")
  printf "%s\t%s\tlammps\tdefault\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n" "$N" "$k" "$np" "$rep" "$secs" \
    "$ke" "$builds" "$(load1)" "$SHARE" "$TRIES" >>"$RES"
}

jamdem_run() {  # dir steps backend threads config rep
  local d=$1 k=$2 be=$3 th=$4 cfg=$5 rep=$6 log
  log="$d/jamdem_${be}_t${th}_${cfg}_r${rep}.log"
  local extra=()
  if [ "$cfg" = lammps_like ]; then
    extra=(--set 'run.integrator="verlet"' --set 'contact.slip="truncate"'
           --set 'contact.torque_arm="contact_point"')
  fi
  OMP_WAIT_POLICY=active measure "$log" "$J" run "$d/conv/scene.toml" --backend "$be" \
    --threads "$th" --set run.steps="$k" --set run.output_every="$k" "${extra[@]}" --json --quiet
  tail -1 "$log" | "$PY" -c '
import json, sys
r = json.loads(sys.stdin.read())
print("\t".join(str(v) for v in (r["wall_seconds"], repr(r["kinetic_energy"]), r["list_builds"])))' |
    while IFS=$'\t' read -r secs ke builds; do
      printf "%s\t%s\tjamdem-%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n" "$N" "$k" "$be" "$cfg" "$th" \
        "$rep" "$secs" "$ke" "$builds" "$(load1)" "$SHARE" "$TRIES" >>"$RES"
    done
}

for spec in $SIZES; do
  N=${spec%%:*}
  K=${spec##*:}
  d="$WORK/n$N"
  mkdir -p "$d"
  cat >"$d/prep.toml" <<EOF
# dense start for the LAMMPS comparison: shuffled lattice at phi 0.84, the paper's law
[particles]
count = $N
phi = 0.84
placement = "lattice"
seed = 1

[contact]
kn = 1.0
kt = 0.1
eta_n = 0.35
eta_t = 0.35
mu = 0.4

[run]
dt = 0.022
steps = $RELAX
skin = 0.3
EOF
  echo "== N = $N: relaxing $RELAX steps, then K = $K steps per run, $REPEATS repeats"
  "$J" run "$d/prep.toml" --backend scalar --json --quiet --out "$d/state.h5" >"$d/prep.json"
  "$PY" "$HERE/convert.py" "$d/state.h5" "$d/conv"
  for rep in $(seq 1 "$REPEATS"); do
    wait_for_load
    echo "   repeat $rep: load $(cut -d' ' -f1-3 /proc/loadavg)"
    lammps_run "$d" "$K" 1 "$rep"
    if [ ${#MPIRUN[@]} -gt 0 ]; then lammps_run "$d" "$K" 2 "$rep"; fi
    for cfg in default lammps_like; do
      jamdem_run "$d" "$K" scalar 1 "$cfg" "$rep"
      jamdem_run "$d" "$K" simd 1 "$cfg" "$rep"
      jamdem_run "$d" "$K" omp-simd 2 "$cfg" "$rep"
    done
  done
  echo "   after timing: load $(cut -d' ' -f1-3 /proc/loadavg)"
done
echo "waited ${WAITED} s in all for the machine to become idle"

"$PY" "$HERE/summarize.py" "$RES" | tee "$WORK/summary.md"
# Untimed: the kinetic energy along the K steps, LAMMPS vs jamdem option by option.
for spec in $SIZES; do
  N=${spec%%:*}
  K=${spec##*:}
  every=$((K / 10 > 0 ? K / 10 : 1))
  "$PY" "$HERE/ke_trace.py" "$J" "$LMP" "$WORK/n$N" "$K" "$every" | tee -a "$WORK/summary.md"
done
echo "raw results: $RES"
