#!/usr/bin/env bash
# Whole-run speed of the simulator: the reference scene (Hertz, e = 0.5, 50000 steps, grown
# from φ 1e-4 to 0.8) at 10³, 10⁴ and 10⁵ spheres on 1 and 2 threads, with the LAMMPS/LIGGGHTS
# timings of the issue for comparison. Prints wall time and ns per particle-step from run.json.
# Usage: bash scripts/bench_sim.sh [COUNTS...]   (default: 1000 10000 100000)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
counts=("${@:-1000 10000 100000}")
out="${TMPDIR:-/tmp}/granpack-bench-sim"
printf "%8s %7s %9s %22s\n" count threads wall_s ns_per_particle_step
for n in ${counts[@]}; do
  for t in 1 2; do
    rm -rf "$out"
    target/release/granpack --threads "$t" generate -q --out "$out" --set "particles.count=$n"
    python3 - "$out/run.json" "$n" "$t" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]:>8} {sys.argv[3]:>7} {r['report']['wall_s']:9.3f} {r['ns_per_particle_step']:22.2f}")
PY
  done
done
