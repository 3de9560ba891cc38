#!/usr/bin/env bash
# Every test of granpack: the Rust suites (release mode: the numerics are heavy), the Python
# package (built from python/ with maturin into a venv this script creates: .venv, or
# $GRANPACK_VENV) with its pytest checks against the CLI, freud, MDAnalysis, ASE, OVITO and
# Dask, LAMMPS (`lammps[mpi]` from PyPI: the exported scene on one and two ranks against the
# built-in engine), Debian's Chromium (a screenshot of the study report), and the cross-checks
# against MDAnalysis and independent format writers, and the manual (mdBook) with its links.
set -euo pipefail
cd "$(dirname "$0")/.."
# No debug info in the test build: linking it is a large share of the run (the release
# profile keeps line tables for profiling the installed binary).
export CARGO_PROFILE_RELEASE_DEBUG=0
cargo test --release
# The benchmarks are not run here, but they must build (cargo test leaves them out).
cargo bench --no-run --quiet
# The manual: the mdBook in docs/ builds, and every link of it and of the README resolves.
bash scripts/book.sh
venv="${GRANPACK_VENV:-.venv}"
if ! "$venv/bin/python" -c "import MDAnalysis, zstandard, meshio, maturin, pytest, freud, ase, ovito, dask.distributed, pandas, psutil, PIL" 2>/dev/null \
  || [ ! -x "$venv/bin/lmp" ] || [ ! -x "$venv/bin/mpirun" ]; then
  echo "setting up $venv (tests/mdanalysis/requirements.txt, python/tests/requirements.txt)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --upgrade pip
  "$venv/bin/pip" install --quiet -r tests/mdanalysis/requirements.txt -r python/tests/requirements.txt
fi
# Debian's Chromium renders the study report in a headless screenshot check.
if ! command -v chromium >/dev/null; then
  echo "installing Debian's chromium (apt-get) for the report's screenshot check"
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
# The package as users install it (`pip install ./python`), built against this checkout; maturin
# is in the venv already, so the build needs no isolated environment (and reuses target/).
venv_bin="$(cd "$venv/bin" && pwd)"
PATH="$venv_bin:$PATH" "$venv/bin/pip" install --quiet --no-build-isolation --force-reinstall --no-deps ./python
# A packing grown by granpack itself (300 spheres to φ 0.6), read back by MDAnalysis.
snapshots=target/mdanalysis-snapshots
target/release/granpack generate -q --out "$snapshots" --set particles.count=300 \
  --set growth.grow_steps=20000 --set growth.grow_every=20 --set growth.alpha_target=0.6 \
  --set "output.milestones=[0.3, 0.6]"
"$venv/bin/python" -W ignore::UserWarning tests/mdanalysis/compare_rdf.py target/release/granpack \
  "$snapshots/phi_0.3.dump" "$snapshots/phi_0.6.dump"
# Every input format, written by independent writers (numpy, gzip, zstandard), read back exactly.
"$venv/bin/python" tests/formats/check_formats.py target/release/granpack
# The Python package: API = CLI bit for bit, freud, adapters, memory, errors, Ctrl-C, Dask.
GRANPACK_BIN=target/release/granpack "$venv/bin/python" -m pytest -q -p no:cacheprovider \
  -W ignore::UserWarning -W ignore::DeprecationWarning python/tests
