#!/usr/bin/env bash
# The trajectory measurement of docs/performance.md: 20 frames of a 10^5-sphere dense random
# packing (one packing written 20 times with timesteps 0, 1000, ...; ~110 MB of text) analysed
# with the default settings. granpack reads frame k+1 while it analyses frame k, so the whole
# process should take little more than the analysis alone. Prints, per run, the wall time, the
# summed read time, the summed analysis time (every other stage of --timings, the writing of
# each frame's results included) and wall / analysis. Usage: bash scripts/bench_trajectory.sh [N] [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-100000}"
frames="${2:-20}"
# GRANPACK=path/to/another/build compares builds.
g="${GRANPACK:-target/release/granpack}"
[ -n "${GRANPACK:-}" ] || cargo build --release --quiet
one="${TMPDIR:-/tmp}/granpack_dense_${n}.dump"
traj="${TMPDIR:-/tmp}/granpack_trajectory_${n}x${frames}.dump"
if [ ! -s "$one" ]; then
  echo "generating $one (dense random packing, N=$n; once)"
  $g synth dense -n "$n" --phi 0.58 --seed 1 --sweeps 200 --scale 8e-5 --style liggghts -o "$one"
fi
if [ ! -s "$traj" ]; then
  for k in $(seq 0 $((frames - 1))); do
    awk -v t=$((1000 * k)) 'NR == 2 { print t; next } { print }' "$one"
  done > "$traj.tmp" && mv "$traj.tmp" "$traj"
fi
ls -l "$traj"
for run in 1 2 3; do
  start=$(date +%s.%N)
  $g analyse "$traj" --out "${TMPDIR:-/tmp}/granpack_trajectory_out" -q --timings 2> "${TMPDIR:-/tmp}/granpack_trajectory.timings"
  end=$(date +%s.%N)
  awk -v wall="$(echo "$end - $start" | bc)" -v run=$run '
    /^timings frame/ {
      n = split($0, parts, ", ")
      for (i = 1; i <= n; i++) {
        m = split(parts[i], w, " ")
        seconds = w[m - 1]
        if (parts[i] ~ /read [0-9.]+ s$/ && i == 1) read += seconds; else analysis += seconds
      }
    }
    END { printf "run %d: wall %.2f s, read %.2f s, analysis %.2f s, wall / analysis %.2f\n", run, wall, read, analysis, wall / analysis }
  ' "${TMPDIR:-/tmp}/granpack_trajectory.timings"
done
