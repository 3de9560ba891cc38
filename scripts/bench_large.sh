#!/usr/bin/env bash
# The large-file measurement of docs/performance.md: a dense random packing of N spheres (default 10^6,
# phi = 0.58, LIGGGHTS %g format, ~55 MB) analysed end to end with the default settings
# (g(r) to 3 d in 300 bins, contacts, q4/q6 with cutoff 1.2 d, all four output files).
# Prints wall time, peak memory and the per-stage times. Usage: bash scripts/bench_large.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-1000000}"
cargo build --release --quiet
g=target/release/granpack
file="${TMPDIR:-/tmp}/granpack_dense_${n}.dump"
if [ ! -s "$file" ]; then
  echo "generating $file (dense random packing, N=$n; once)"
  $g synth dense -n "$n" --phi 0.58 --seed 1 --sweeps 200 --scale 8e-5 --style liggghts -o "$file"
fi
ls -l "$file"
for run in 1 2 3; do
  /usr/bin/time -f "run $run: wall %e s, peak memory %M KB" $g analyse "$file" --out "${TMPDIR:-/tmp}/granpack_large_out" -q --timings
done
