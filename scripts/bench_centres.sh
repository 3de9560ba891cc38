#!/usr/bin/env bash
# The --centres speed-up of docs/performance.md: the 10^6-sphere file of scripts/bench_large.sh analysed
# exactly and with --centres 0.1 and 0.01, alternately in one shell (so that the host's load
# falls on all alike), three rounds. Prints, per run, the wall time and the sum of the stages
# --centres acts on (g(r) + contacts + bond list + Steinhardt), and at the end the ratio of the
# medians of that sum, exact over subsampled. Usage: bash scripts/bench_centres.sh [N] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-1000000}"
rounds="${2:-3}"
cargo build --release --quiet
g=target/release/granpack
file="${TMPDIR:-/tmp}/granpack_dense_${n}.dump"
if [ ! -s "$file" ]; then
  $g synth dense -n "$n" --phi 0.58 --seed 1 --sweeps 200 --scale 8e-5 --style liggghts -o "$file"
fi
log=$(mktemp)
for r in $(seq "$rounds"); do
  for c in exact 0.1 0.01; do
    args=()
    [ "$c" = exact ] || args=(--centres "$c")
    start=$(date +%s.%N)
    line=$($g analyse "$file" -q --timings "${args[@]}" 2>&1 | grep '^timings')
    end=$(date +%s.%N)
    stages=$(echo "$line" | sed -E 's/.*g\(r\) ([0-9.]+) s, contacts ([0-9.]+) s, bond list ([0-9.]+) s, steinhardt ([0-9.]+) s.*/\1 \2 \3 \4/' | awk '{print $1+$2+$3+$4}')
    wall=$(echo "$end - $start" | bc)
    echo "$c $stages $wall" >> "$log"
    echo "round $r, centres $c: g(r)+contacts+bonds+Steinhardt ${stages} s, wall ${wall} s"
  done
done
python3 - "$log" <<'PY'
import sys, statistics as st
rows = [l.split() for l in open(sys.argv[1])]
med = {c: (st.median(float(r[1]) for r in rows if r[0] == c), st.median(float(r[2]) for r in rows if r[0] == c)) for c in ("exact", "0.1", "0.01")}
for c in ("0.1", "0.01"):
    print(f"--centres {c}: stages {med['exact'][0] / med[c][0]:.1f}x faster ({med[c][0]:.3f} s vs {med['exact'][0]:.3f} s), whole run {med['exact'][1] / med[c][1]:.1f}x ({med[c][1]:.2f} s vs {med['exact'][1]:.2f} s)")
PY
rm -f "$log"
