#!/usr/bin/env bash
# Kill-and-resume trials (docs/checkpoint.md): a checkpointed run is killed with SIGKILL at
# random moments (up to --kills times per trial, while it steps or while it writes a
# checkpoint), resumed with `jamdem run --resume` each time, and its final state_hash is
# compared with that of the uninterrupted run. Exit 0 only when every trial was killed at
# least once and ended identical. With --signal INT or TERM the run is asked to stop
# instead: each stop must end with status 130 or 143, a message that says how to continue
# and the --out file marked interrupted, before the resume.
#
#   tests/kill_resume.sh [--bin build/bin/jamdem] [--trials 20] [--kills 3] [--seed 1]
#                        [--scene FILE] [--every-steps 200] [--backend auto] [--signal KILL]
#                        [-- EXTRA RUN ARGS]
#
# The default scene is a small compaction to a static pressure with probes, bisection and a
# biaxial test, so kills land in the compaction, in relaxing forks, in the bisection and in
# the biaxial relaxations.
set -u

bin=build/bin/jamdem
trials=20
kills=3
seed=1
scene=""
every=200
backend=auto
signal=KILL
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    --trials) trials="$2"; shift 2 ;;
    --kills) kills="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --scene) scene="$2"; shift 2 ;;
    --every-steps) every="$2"; shift 2 ;;
    --backend) backend="$2"; shift 2 ;;
    --signal) signal="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
    *) echo "kill_resume.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ ! -x "$bin" ]; then echo "kill_resume.sh: no jamdem binary at $bin (--bin)" >&2; exit 2; fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")

work=$(mktemp -d "${TMPDIR:-/tmp}/jamdem_kill_resume.XXXXXX")
trap 'rm -rf "$work"' EXIT
if [ -z "$scene" ]; then
  scene="$work/scene.toml"
  cat > "$scene" <<'EOF'
[particles]
count = 200
seed = 5
[protocol]
kind = "compact"
strain_rate = 2e-2
pressure_target = 0.005
probe_every = 3
keep_states = 8
max_relax_steps = 1500
min_relax_steps = 50
[biaxial]
enabled = true
increments = 2
EOF
fi
RANDOM=$seed

hash_of() { sed -n 's/.*"state_hash":"\([0-9a-f]*\)".*/\1/p' "$1" | tail -1; }
now_ms() { date +%s%3N; }

# the reference, and how long a checkpointed run takes (the window for the kills)
"$bin" run "$scene" --backend "$backend" --json --quiet "${extra[@]}" > "$work/ref.json" || {
  echo "kill_resume.sh: the uninterrupted run failed" >&2; exit 1; }
ref=$(hash_of "$work/ref.json")
t0=$(now_ms)
"$bin" run "$scene" --backend "$backend" --json --quiet --checkpoint "$work/timing.h5" --every-steps "$every" \
  "${extra[@]}" > /dev/null || { echo "kill_resume.sh: the checkpointed run failed" >&2; exit 1; }
window=$(( $(now_ms) - t0 ))
[ "$window" -lt 50 ] && window=50
echo "kill_resume: reference hash $ref; a checkpointed run takes ${window} ms; $trials trials, up to $kills kills each"

identical=0
bad_stops=0
unkilled=0
total_kills=0
write_kills=0
for t in $(seq 1 "$trials"); do
  d="$work/trial$t"
  cp="$d/c.h5"
  # A trial counts only with at least one kill: when the first run finishes before its
  # kill, the window shrinks to 3/4 of that run's length and the trial starts again.
  for attempt in 1 2 3 4 5 6 7 8; do
    rm -rf "$d"
    mkdir -p "$d"
    n_kills=0
    resumes=0
    rc=1
    while :; do
      if [ -e "$cp" ] || [ -e "$cp.prev" ]; then
        args=(run --resume "$cp" --backend "$backend" --json --quiet --out "$d/o.h5")
        resumes=$((resumes + 1))
      else
        args=(run "$scene" --backend "$backend" --json --quiet --out "$d/o.h5" --checkpoint "$cp" --every-steps "$every" "${extra[@]}")
      fi
      started=$(now_ms)
      "$bin" "${args[@]}" > "$d/out.json" 2> "$d/err.txt" &
      pid=$!
      if [ "$n_kills" -lt "$kills" ]; then
        ms=$(( (RANDOM * 32768 + RANDOM) % window ))
        sleep "$(printf '%d.%03d' $((ms / 1000)) $((ms % 1000)))"
        if kill -s "$signal" "$pid" 2> /dev/null; then
          wait "$pid" 2> /dev/null
          src=$?
          if [ "$signal" != KILL ] && [ "$src" -ne 0 ]; then  # 0: it ended before the signal
            want=$([ "$signal" = TERM ] && echo 143 || echo 130)
            st=$(/usr/bin/python3 -c 'import h5py,sys; print(h5py.File(sys.argv[1],"r").attrs["status"])' "$d/o.h5" 2>&1)
            if [ "$src" -ne "$want" ] || ! grep -q -- "--resume" "$d/err.txt" || [ "$st" != interrupted ]; then
              echo "trial $t: SIG$signal gave status $src (want $want), file status '$st', message: $(tail -1 "$d/err.txt")"
              bad_stops=$((bad_stops + 1))
            fi
          fi
          n_kills=$((n_kills + 1))
          [ -e "$cp.tmp" ] && write_kills=$((write_kills + 1))  # killed while writing a checkpoint
          continue
        fi
      fi
      wait "$pid"
      rc=$?
      if [ "$n_kills" -eq 0 ]; then
        took=$(( $(now_ms) - started ))
        window=$(( took * 3 / 4 ))
        [ "$window" -lt 20 ] && window=20
      fi
      break
    done
    [ "$n_kills" -gt 0 ] && break
  done
  total_kills=$((total_kills + n_kills))
  [ "$n_kills" -eq 0 ] && unkilled=$((unkilled + 1))
  h=$(hash_of "$d/out.json")
  if [ "$rc" -eq 0 ] && [ "$h" = "$ref" ]; then
    identical=$((identical + 1))
    verdict=identical
  else
    verdict="DIFFERENT (rc $rc, hash '${h}'; $(tail -2 "$d/err.txt" | tr '\n' ' '))"
  fi
  echo "trial $t: $n_kills kills, $resumes resumes, hash $h: $verdict"
  rm -rf "$d"
done
echo "kill_resume: $trials trials, $identical identical, $total_kills SIG$signal ($write_kills during a checkpoint write), $unkilled trials never stopped, $bad_stops stops not reported as asked"
[ "$identical" -eq "$trials" ] && [ "$unkilled" -eq 0 ] && [ "$bad_stops" -eq 0 ]
