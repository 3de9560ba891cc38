#!/usr/bin/env bash
# The contact-file measurement of docs/performance.md: the 10^6-sphere dense random packing of
# scripts/bench_large.sh with a LAMMPS-style contact file (every pair within 1.1 (r_i + r_j), the
# touching ones with a Hooke force; scripts/make_contacts.py, needs numpy and scipy), analysed
# with --contacts: the contact file's read, and the load, fabric and chains of its contacts,
# per run (--timings), beside the whole process. Usage: bash scripts/bench_contacts.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-1000000}"
python="${PYTHON:-.venv/bin/python}"
cargo build --release --quiet
g=target/release/granpack
atoms="${TMPDIR:-/tmp}/granpack_dense_${n}.dump"
pairs="${TMPDIR:-/tmp}/granpack_dense_${n}.pairs.dump"
if [ ! -s "$atoms" ]; then
  echo "generating $atoms (dense random packing, N=$n; once)"
  $g synth dense -n "$n" --phi 0.58 --seed 1 --sweeps 200 --scale 8e-5 --style liggghts -o "$atoms"
fi
[ -s "$pairs" ] || "$python" scripts/make_contacts.py "$atoms" "$pairs"
ls -l "$atoms" "$pairs"
columns='id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],fny=c_pf[3],fnz=c_pf[4],ftx=c_pf[5],fty=c_pf[6],ftz=c_pf[7]'
for run in 1 2 3; do
  /usr/bin/time -f "run $run: wall %e s, peak memory %M KB" \
    $g analyse "$atoms" --contacts "$pairs" --contact-columns "$columns" --out "${TMPDIR:-/tmp}/granpack_contacts_out" -q --timings 2>&1 \
    | sed -E 's/.*(contact file [0-9.]+ s, load [0-9.]+ s).*/\1/'
done
