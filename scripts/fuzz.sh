#!/usr/bin/env bash
# Runs the input fuzzer (tests/suite/fuzz_inputs.rs) for many cases with fresh seeds:
#   bash scripts/fuzz.sh [CASES_PER_SEED] [SEEDS]      (default 1000000 cases, 4 seeds)
# Failing inputs land in target/fuzz-failures/; copy each into fixtures/fuzz/ once fixed.
set -euo pipefail
cd "$(dirname "$0")/.."
cases="${1:-1000000}"
seeds="${2:-4}"
for _ in $(seq "$seeds"); do
  seed=$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')
  echo "seed $seed, $cases cases"
  GRANPACK_FUZZ_SEED="$seed" GRANPACK_FUZZ_CASES="$cases" \
    cargo test --release --test suite fuzz_inputs::mutated -- --nocapture 2>&1 | grep -E "^fuzz:|^case|failed"
done
