#!/usr/bin/env bash
# What the scene policies cost (docs/commands/generate.md, "Polydisperse and frictional scenes"): the reference
# scene (Hertz, e 0.5, 50 000 steps, seed 1) with today's kernel, with friction μ = 0.5
# (granpack and, exported, LAMMPS on 1 rank), and a lognormal polydisperse scene (median 2 µm,
# σ 0.3, truncated at 1.2 µm; granpack and LAMMPS), one after the other in this script on this machine.
# Prints wall time, ns per particle-step and, for friction, the extra cost per contact.
# Usage: bash scripts/bench_scenes.sh [N ...]   (default: 1000 10000)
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
friction=(--set contact.tangential=history --set contact.friction_coefficient=0.5)
lognormal=(--set 'particles.radius_distribution={kind="lognormal", median_m=2e-6, sigma=0.3, min_m=1.2e-6}')
wall() { local t0 t1; t0=$(date +%s.%N); "$@" > /dev/null 2>&1; t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" "BEGIN { print b - a }"; }
report() { printf "N=%-6s %-34s %7.2f s  %6.1f ns per particle-step\n" "$1" "$2" "$3" "$(awk -v t="$3" -v n="$1" -v s="$steps" "BEGIN { print t * 1e9 / (n * s) }")"; }
contacts() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['report']['counters']['contact_evaluations'])" "$1/run.json"; }
for n in ${@:-1000 10000}; do
  set_n=(--set particles.count=$n)
  t_ref=$(wall "$g" --threads 1 generate -q "${set_n[@]}" --out "$tmp/ref_$n")
  report "$n" "granpack, reference kernel" "$t_ref"
  t_fric=$(wall "$g" --threads 1 generate -q "${set_n[@]}" "${friction[@]}" --out "$tmp/fric_$n")
  report "$n" "granpack, friction mu 0.5" "$t_fric"
  c=$(contacts "$tmp/fric_$n")
  awk -v a="$t_ref" -v b="$t_fric" -v c="$c" 'BEGIN { printf "         friction costs %.1f ns more per contact evaluation (%.3e of them)\n", (b - a) * 1e9 / c, c }'
  "$g" export lammps -q "${set_n[@]}" "${friction[@]}" --out "$tmp/lf_$n"
  report "$n" "LAMMPS 1 rank, friction mu 0.5" "$(cd "$tmp/lf_$n" && wall "$bin/lmp" -in in.granpack -screen none)"
  [ -s "$tmp/lf_$n/phi_0.8.dump" ] || { echo "LAMMPS wrote no phi_0.8.dump" >&2; exit 1; }
  report "$n" "granpack, lognormal sigma 0.3" "$(wall "$g" --threads 1 generate -q "${set_n[@]}" "${lognormal[@]}" --out "$tmp/logn_$n")"
  "$g" export lammps -q "${set_n[@]}" "${lognormal[@]}" --out "$tmp/ll_$n"
  report "$n" "LAMMPS 1 rank, lognormal sigma 0.3" "$(cd "$tmp/ll_$n" && wall "$bin/lmp" -in in.granpack -screen none)"
  [ -s "$tmp/ll_$n/phi_0.8.dump" ] || { echo "LAMMPS wrote no phi_0.8.dump" >&2; exit 1; }
done
