#!/usr/bin/env bash
# Every test of granpack: the Rust suites (release mode: the numerics are heavy) and the
# cross-checks against MDAnalysis and independent format writers, in a Python venv this script creates (.venv, or $GRANPACK_VENV).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release
venv="${GRANPACK_VENV:-.venv}"
if ! "$venv/bin/python" -c "import MDAnalysis, zstandard, meshio" 2>/dev/null; then
  echo "setting up $venv with MDAnalysis and the format writers (tests/mdanalysis/requirements.txt)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --upgrade pip
  "$venv/bin/pip" install --quiet -r tests/mdanalysis/requirements.txt
fi
# A packing grown by granpack itself (300 spheres to φ 0.6), read back by MDAnalysis.
snapshots=target/mdanalysis-snapshots
target/release/granpack generate -q --out "$snapshots" --set particles.count=300 \
  --set growth.grow_steps=20000 --set growth.grow_every=20 --set growth.alpha_target=0.6 \
  --set "output.milestones=[0.3, 0.6]"
"$venv/bin/python" -W ignore::UserWarning tests/mdanalysis/compare_rdf.py target/release/granpack \
  "$snapshots/phi_0.3.dump" "$snapshots/phi_0.6.dump"
# Every input format, written by independent writers (numpy, gzip, zstandard), read back exactly.
"$venv/bin/python" tests/formats/check_formats.py target/release/granpack
