#!/usr/bin/env bash
# A pour on granpack (1 and 2 threads) and on LAMMPS (1 rank), in one script
# (docs/performance.md): a built-in pour scene run until at rest — pour-box (3000 spheres of
# 2 mm, μ 0.5, four batches) by default, or pour-lammps (LAMMPS examples/pour). Prints each
# engine's wall time, steps to rest and µs per step, and the bed's φ and Z.
# Usage: bash scripts/bench_pour.sh [SCENE] [LMP]   (LMP default: .venv/bin/lmp)
set -euo pipefail
cd "$(dirname "$0")/.."
scene="${1:-pour-box}"
lmp="${2:-$PWD/.venv/bin/lmp}"
cargo build --release --quiet
bin=$PWD/target/release/granpack
out="${TMPDIR:-/tmp}/granpack-bench-$scene"
rm -rf "$out" && mkdir -p "$out"
bed() { "$bin" analyse "$1" --region bed --json -q | python3 -c '
import json, sys
f = json.load(sys.stdin)["frames"][0]
print("bed phi %.4f, Z %.3f" % (f["region"]["phi"], f["contacts"]["z_mean"]))'; }
for t in 1 2; do
  start=$(date +%s.%N)
  "$bin" --threads "$t" generate "$scene" -q --out "$out/granpack_$t"
  end=$(date +%s.%N)
  steps=$(python3 -c "import json; print(json.load(open('$out/granpack_$t/settled.json'))['step'])")
  python3 -c "print(f'granpack, $t thread(s): {$end - $start:.2f} s wall, $steps steps, {($end - $start) * 1e6 / $steps:.1f} µs per step; ', end='')"
  bed "$out/granpack_$t/settled.dump"
done
"$bin" export lammps "$scene" -q --out "$out/lammps"
start=$(date +%s.%N)
(cd "$out/lammps" && LD_LIBRARY_PATH="$(dirname "$(dirname "$lmp")")/lib:${LD_LIBRARY_PATH:-}" \
  "$lmp" -in in.granpack -log log.lammps -screen none)
end=$(date +%s.%N)
steps=$(grep -E '^ +[0-9]+ +[0-9]+ +[0-9.e+-]+ *$' "$out/lammps/log.lammps" | tail -1 | awk '{print $1}')
python3 -c "print(f'LAMMPS, 1 rank: {$end - $start:.2f} s wall, $steps steps, {($end - $start) * 1e6 / $steps:.1f} µs per step; ', end='')"
bed "$out/lammps/settled.dump"
