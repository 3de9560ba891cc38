#!/usr/bin/env bash
# The reading measurement of docs/performance.md: the `read` stage of `analyse --timings` (open,
# parse, assemble the frame) on each FILE (default: the 10^6-sphere text dump of
# scripts/bench_large.sh, generated once; `cargo bench --bench analysis -- read` writes the same
# particles as a LAMMPS binary dump, /tmp/granpack-bench/dense_1000000.bin), this build
# alternated with another (BASE=path/to/granpack) so that both see the same load. Prints each
# build's times per file, sorted, and MB/s at the median.
# Usage: [BASE=path] bash scripts/bench_read.sh [RUNS] [FILE...]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
shift || true
cargo build --release --quiet
g=target/release/granpack
files=("$@")
if [ ${#files[@]} -eq 0 ]; then
  files=("${TMPDIR:-/tmp}/granpack_dense_1000000.dump")
  if [ ! -s "${files[0]}" ]; then
    echo "generating ${files[0]} (dense random packing, N=10^6; once)"
    $g synth dense -n 1000000 --phi 0.58 --seed 1 --sweeps 200 --scale 8e-5 --style liggghts -o "${files[0]}"
  fi
fi
builds=("$g")
[ -n "${BASE:-}" ] && builds+=("$BASE")
for file in "${files[@]}"; do
  bytes=$(stat -c %s "$file")
  declare -A times=()
  for _ in $(seq "$runs"); do
    for b in "${builds[@]}"; do
      t=$($b analyse "$file" -q --timings 2>&1 | grep -o 'read [0-9.]* s' | head -1 | cut -d' ' -f2)
      times[$b]="${times[$b]:-} $t"
    done
  done
  for b in "${builds[@]}"; do
    sorted=$(echo ${times[$b]} | tr ' ' '\n' | sort -n | tr '\n' ' ')
    median=$(echo $sorted | tr ' ' '\n' | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
    mbs=$(awk -v b="$bytes" -v t="$median" 'BEGIN {printf "%.0f", b / t / 1e6}')
    echo "$(basename "$file"), $b: read ${sorted}s; median $median s, $mbs MB/s"
  done
  unset times
done
