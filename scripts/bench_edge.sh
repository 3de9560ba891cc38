#!/usr/bin/env bash
# The cost of g(r)'s edge correction (docs/performance.md): the 10^6-sphere packing of
# scripts/bench_large.sh analysed in a box region half the box thick (its faces across z), with
# `--edge none` (every particle of the window a centre, normalised by its volume: the same pairs
# as the correction counts), `--edge isotropic` (the default: those pairs normalised by the
# window's set covariance) and `--edge guard` (only centres r_max inside the faces), each run
# three times in turn. The correction's own cost is isotropic over none; the window estimator's
# cost over the guard estimator is isotropic over guard. Usage: bash scripts/bench_edge.sh [N]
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
# The box edge from the dump's z bounds; the region spans a quarter to three quarters of it.
read -r lo hi < <(sed -n '8p' "$file")
region=$(awk -v lo="$lo" -v hi="$hi" 'BEGIN { q = (hi - lo) / 4; printf "box:%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", lo - 1, hi + 1, lo - 1, hi + 1, lo + q, hi - q }')
echo "region $region"
declare -A best
for run in 1 2 3; do
  for edge in none isotropic guard; do
    t0=$(date +%s.%N)
    $g analyse "$file" --region "$region" --edge "$edge" -q --out "${TMPDIR:-/tmp}/granpack_edge_$edge"
    t=$(echo "$(date +%s.%N) - $t0" | bc)
    echo "run $run, --edge $edge: $t s"
    if [ -z "${best[$edge]:-}" ] || (( $(echo "$t < ${best[$edge]}" | bc) )); then best[$edge]=$t; fi
  done
done
echo "best of 3: none ${best[none]} s, isotropic ${best[isotropic]} s, guard ${best[guard]} s"
echo "isotropic / none  = $(echo "scale=3; ${best[isotropic]} / ${best[none]}" | bc)"
echo "isotropic / guard = $(echo "scale=3; ${best[isotropic]} / ${best[guard]}" | bc)"
