#!/usr/bin/env bash
# Strong scaling of the Individual kernel (docs/performance.md): a frictional (μ 0.5, tangential
# history), lognormal (σ 0.3) growth of N spheres (default 10^4) from φ 0.2 to 0.6 in 20000
# steps, on 1 and 2 threads; prints wall time, ns per particle-step and the stage times of
# run.json. Usage: bash scripts/bench_friction.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-10000}"
cargo build --release --quiet
out="${TMPDIR:-/tmp}/granpack-bench-friction"
for t in 1 2; do
  rm -rf "$out"
  target/release/granpack --threads "$t" generate -q --out "$out" \
    --set contact.tangential=history --set contact.friction_coefficient=0.5 \
    --set 'particles.radius_distribution={kind="lognormal", median_m=2e-6, sigma=0.3, min_m=1.2e-6}' \
    --set "particles.count=$n" --set growth.grow_steps=20000 --set growth.alpha_start=0.2 \
    --set growth.alpha_target=0.6 --set 'output.milestones=[0.6]' 2>/dev/null
  python3 - "$out/run.json" "$t" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
c = r["report"]["counters"]
print(f"{sys.argv[2]} thread(s): wall {r['report']['wall_s']:.2f} s, {r['ns_per_particle_step']:.1f} ns per particle-step; "
      f"contacts {c['contacts_s']:.2f} s, broad phase {c['broad_phase_s']:.2f} s ({c['list_builds']} list builds), integrate {c['integrate_s']:.2f} s")
PY
done
