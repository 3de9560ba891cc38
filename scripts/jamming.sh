#!/bin/bash
# Jammed coordination with and without friction: grow to each target φ, relax at fixed radius
# (relax_steps, strongly damped, e = 0.1) until the kinetic energy is gone, then count contacts
# over the non-rattlers (`--rattlers`: recursive removal of particles with < 4 contacts).
# Usage: scripts/jamming.sh [BIN] [COUNT] [SEEDS]   (default target/release/granpack 2000 2)
set -euo pipefail
BIN=${1:-target/release/granpack}
N=${2:-2000}
SEEDS=${3:-2}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
printf "%-4s %-6s %-5s %10s %10s %10s %12s\n" mu target seed Z Z_nr rattlers "mean_delta/d"
for mu in 0 0.5; do
  if [ "$mu" = 0 ]; then fr="--set contact.tangential=none"; else fr="--set contact.tangential=history --set contact.friction_coefficient=$mu"; fi
  for target in 0.56 0.58 0.6 0.62 0.63 0.64 0.645 0.65 0.66 0.68; do
    for seed in $(seq 1 "$SEEDS"); do
      out="$WORK/mu${mu}_phi${target}_s${seed}"
      # shellcheck disable=SC2086
      "$BIN" generate -q --seed "$seed" --set particles.count="$N" --set material.restitution=0.1 \
        --set growth.alpha_target="$target" --set growth.grow_steps=100000 --set growth.grow_every=50 \
        --set growth.relax_steps=40000 --set "output.milestones=[$target]" $fr --out "$out" >/dev/null
      "$BIN" analyse "$out/relaxed.dump" --rattlers --json > "$out/summary.json"
      python3 - "$out/summary.json" "$mu" "$target" "$seed" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s = s["frames"][0] if "frames" in s else s
c = s["contacts"]
print(f"{sys.argv[2]:<4} {sys.argv[3]:<6} {sys.argv[4]:<5} {c['z_mean']:10.4f} {(c.get('z_non_rattler') or float('nan')):10.4f} {c.get('rattler_fraction', float('nan')):10.4f} {c['mean_overlap_over_d']:12.6f}")
PY
    done
  done
done
