#!/usr/bin/env bash
# Prints the state_hash of a scene for every backend and thread count, as a table.
#   bench/determinism.sh [SCENE.toml] [--set section.key=value ...]
# (no scene: driver/scenes/gas.toml, 20,000 steps of a granular gas). Every row must show the same hash; the last line
# says whether they agree (exit 1 if not). Needs build/bin/jamdem (.ci/setup).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${JAMDEM:-build/bin/jamdem}
args=("$@")
if [ ${#args[@]} -eq 0 ] || [[ ${args[0]} == --* ]]; then args=(driver/scenes/gas.toml "${args[@]}"); fi
configs=("scalar 1" "omp 1" "omp 2" "omp 3" "simd:avx2 1" "simd:avx512 1"
         "omp-simd:avx2 1" "omp-simd:avx2 2" "omp-simd:avx2 3"
         "omp-simd:avx512 1" "omp-simd:avx512 2" "omp-simd:avx512 3")
printf '%-18s %-8s %-18s %s\n' backend threads state_hash particle-steps/s
first="" ok=1
for c in "${configs[@]}"; do
  set -- $c
  if ! line=$("$bin" run "${args[@]}" --backend "$1" --threads "$2" --json --quiet 2>/tmp/determinism.err | tail -1); then
    printf '%-18s %-8s %s\n' "$1" "$2" "not available: $(head -1 /tmp/determinism.err)"
    continue
  fi
  hash=$(sed -E 's/.*"state_hash":"([0-9a-f]+)".*/\1/' <<<"$line")
  rate=$(sed -E 's/.*"particle_steps_per_second":([0-9.e+]+).*/\1/' <<<"$line")
  printf '%-18s %-8s %-18s %.3g\n' "$1" "$2" "$hash" "$rate"
  [ -z "$first" ] && first=$hash
  [ "$hash" = "$first" ] || ok=0
done
if [ $ok = 1 ]; then echo "all hashes agree: $first"; else echo "HASHES DIFFER"; exit 1; fi
