#!/usr/bin/env bash
# The Voronoi measurement of docs/performance.md: dense random packings of N spheres (phi = 0.58, the
# files of bench_large.sh) analysed with the default settings, then with --voronoi, in the same
# script; then freud's locality.Voronoi (no radii) on the same positions as the peer, when the
# test venv (.venv) has freud. Prints wall time and peak memory of each, and granpack's stage
# times. Usage: bash scripts/bench_voronoi.sh [N ...]   (default: 100000 1000000)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
g=target/release/granpack
sizes=("${@:-100000 1000000}")
for n in ${sizes[@]}; do
  file="${TMPDIR:-/tmp}/granpack_dense_${n}.dump"
  if [ ! -s "$file" ]; then
    echo "generating $file (dense random packing, N=$n; once)"
    $g synth dense -n "$n" --phi 0.58 --seed 1 --sweeps 200 --scale 8e-5 --style liggghts -o "$file"
  fi
  for run in 1 2; do
    /usr/bin/time -f "N=$n default  run $run: wall %e s, peak memory %M KB" $g analyse "$file" -q
    /usr/bin/time -f "N=$n --voronoi run $run: wall %e s, peak memory %M KB" $g analyse "$file" -q --voronoi --timings
  done
  if [ -x .venv/bin/python ] && .venv/bin/python -c "import freud" 2>/dev/null; then
    /usr/bin/time -f "N=$n freud locality.Voronoi: wall %e s, peak memory %M KB" .venv/bin/python - "$file" <<'PY'
import sys, time, numpy as np, freud
path = sys.argv[1]
with open(path) as f:
    lines = f.readlines()
n = int(lines[3]); lo_hi = [list(map(float, lines[5 + k].split()[:2])) for k in range(3)]
cols = lines[8].split()[2:]
data = np.loadtxt(lines[9:9 + n])
ix = [cols.index(c) for c in ("x", "y", "z")]
L = np.array([h - l for l, h in lo_hi]); lo = np.array([l for l, _ in lo_hi])
pts = data[:, ix] - lo - L / 2
t = time.perf_counter()
v = freud.locality.Voronoi().compute((freud.box.Box.from_box(L), pts))
print(f"freud Voronoi compute only: {time.perf_counter() - t:.2f} s, sum of volumes / box = {v.volumes.sum() / L.prod():.12f}")
PY
  fi
done
