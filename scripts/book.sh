#!/usr/bin/env bash
# Builds the manual (the mdBook in docs/) into target/book/ and checks its links. mdBook is
# installed from crates.io into target/tools/ on first use (no default features: the
# build alone, not its server), so a clean machine needs only cargo.
set -euo pipefail
cd "$(dirname "$0")/.."
mdbook="target/tools/bin/mdbook"
if [ ! -x "$mdbook" ]; then
  echo "installing mdbook into target/tools (cargo install, once)"
  cargo install --quiet --locked --no-default-features --version 0.5.4 --root target/tools mdbook
fi
"$mdbook" build docs
python3 scripts/check_links.py
