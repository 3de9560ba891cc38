#!/usr/bin/env bash
# The engine comparison of docs/performance.md: the reference scene (N spheres grown from phi 1e-4 to 0.8
# in 50 000 steps, Hertz, e = 0.5, seed 1) on granpack's engine (1 thread and all threads) and
# exported with `granpack export lammps` to LAMMPS on 1 and 2 MPI ranks, in one script on the
# same machine. Prints the wall time and the cost per particle-step of each.
# Usage: bash scripts/bench_engines.sh [N ...]   (default: 1000 10000)
# Needs the test venv's LAMMPS (.venv/bin/lmp and mpirun: scripts/test.sh installs lammps[mpi]).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
g="$PWD/target/release/granpack"
bin="$PWD/.venv/bin"
[ -x "$bin/lmp" ] || { echo "no $bin/lmp: run scripts/test.sh first (it installs lammps[mpi])" >&2; exit 1; }
export LD_LIBRARY_PATH="$PWD/.venv/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
steps=50000
wall() { local t0 t1; t0=$(date +%s.%N); "$@" > /dev/null 2>&1; t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" "BEGIN { print b - a }"; }
report() { printf "N=%-6s %-28s %7.2f s  %6.1f ns per particle-step\n" "$1" "$2" "$3" "$(awk -v t="$3" -v n="$1" -v s="$steps" "BEGIN { print t * 1e9 / (n * s) }")"; }
for n in ${@:-1000 10000}; do
  set_n=(--set particles.count=$n)
  report "$n" "granpack, 1 thread" "$(wall "$g" --threads 1 generate -q "${set_n[@]}" --out "$tmp/g1_$n")"
  report "$n" "granpack, 2 threads" "$(wall "$g" --threads 2 generate -q "${set_n[@]}" --out "$tmp/g2_$n")"
  "$g" export lammps -q "${set_n[@]}" --out "$tmp/l_$n"
  cp -r "$tmp/l_$n" "$tmp/l2_$n"
  report "$n" "LAMMPS, 1 rank" "$(cd "$tmp/l_$n" && wall "$bin/lmp" -in in.granpack -screen none)"
  report "$n" "LAMMPS, 2 ranks (mpirun -np 2)" "$(cd "$tmp/l2_$n" && wall "$bin/mpirun" -np 2 "$bin/lmp" -in in.granpack -screen none)"
  for d in "$tmp/l_$n" "$tmp/l2_$n"; do
    [ -s "$d/phi_0.8.dump" ] || { echo "LAMMPS wrote no phi_0.8.dump in $d" >&2; exit 1; }
  done
done
