#!/usr/bin/env bash
# How long Ctrl-C takes to stop an analysis, in the CLI (exit 130, frames done written) and in
# Python (KeyboardInterrupt), with SIGINT sent at several moments of a --voronoi analysis:
#   bash scripts/interrupt_latency.sh [DUMP]     (default: an ideal gas of 10^6 spheres at φ 0.58)
# Latency = from the signal to the process' exit (CLI) or to the exception (Python).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/granpack
py="${GRANPACK_VENV:-.venv}/bin/python"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
dump="${1:-$work/gas.dump}"
[ -f "$dump" ] || "$bin" synth gas -q -n 1000000 --phi 0.58 -o "$dump"
for t in 0.3 0.8 1.3 1.8 2.3 2.8 3.3; do
  "$bin" analyse "$dump" --voronoi -q > /dev/null 2>&1 &
  pid=$!
  sleep "$t"
  t0=$(date +%s.%N)
  kill -INT "$pid" || true
  wait "$pid" || true
  t1=$(date +%s.%N)
  printf 'CLI, SIGINT at %s s: exited after %.3f s\n' "$t" "$(echo "$t1 - $t0" | bc)"
done
"$py" - "$dump" <<'PY'
import os, signal, sys, threading, time
import granpack
f = next(iter(granpack.read(sys.argv[1])))
for delay in [0.5, 1.5, 2.5, 3.5]:
    sent = {}
    def fire():
        sent["t"] = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)
    threading.Timer(delay, fire).start()
    try:
        granpack.analyse(f, voronoi=True)
        print(f"Python, SIGINT at {delay} s: finished first")
    except KeyboardInterrupt:
        print(f"Python, SIGINT at {delay} s: KeyboardInterrupt after {time.perf_counter() - sent['t']:.3f} s")
PY
