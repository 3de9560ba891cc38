"""The Python package against the CLI and freud on one 10^6-sphere packing (the table of docs/performance.md).

The packing is `granpack synth dense` (phi 0.58, written once with full precision). Each
measurement runs in its own process, alternating, five times; medians are printed (this host is shared: single runs vary by ±10 %).
- CLI: `granpack analyse FILE -q --timings` — the sum of its analysis stages (neighbours,
  g(r), contacts, bond list, Steinhardt, gather), i.e. without parse and output;
- Python: the file read into NumPy arrays first (not timed), then `granpack.analyse(frame)`
  timed around the call, which includes building the summary dict and the result arrays;
- freud 3.4 on the same arrays: RDF (300 bins to 3 d) and Steinhardt (l = 4, 6, ball 1.2 d).
Settings everywhere: g(r) to 3 d in 300 bins, contacts, q4/q6 with cutoff 1.2 d. Peak memory is
each process's maximum resident set (the Python one holds the input arrays, 32 MB).
Usage: python scripts/bench_python.py GRANPACK_BINARY [N]
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile

binary = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000
dump = os.path.join(tempfile.gettempdir(), f"granpack_bench_python_{n}.dump")
if not os.path.exists(dump):
    subprocess.run([binary, "synth", "dense", "-n", str(n), "--phi", "0.58", "--seed", "1",
                    "--sweeps", "200", "-o", dump], check=True)

PY = r"""
import json, sys, time, resource, numpy as np, granpack
f = next(iter(granpack.read(sys.argv[1])))
frame = granpack.Frame(np.array(f.positions), np.array(f.radii), f.box)
del f
with open("/proc/self/statm") as m:
    before_kb = int(m.read().split()[1]) * 4
t = time.perf_counter()
a = granpack.analyse(frame, rmax="3d", bins=300, neighbours="cutoff:1.2d")
wall = time.perf_counter() - t
print(json.dumps({"wall": wall, "stages": sum(a.times.values()), "before_kb": before_kb}))
"""

# The binding's own overhead, free of process-to-process noise: in one process, alternating,
# the command line's code path (granpack.cli, the same compiled engine) and granpack.analyse.
SAME = r"""
import contextlib, io, json, os, re, sys, time, granpack
path = sys.argv[1]
f = next(iter(granpack.read(path)))
cli, api = [], []
for _ in range(5):
    r, w = os.pipe()
    saved = os.dup(2); os.dup2(w, 2)
    granpack.cli(["analyse", path, "-q", "--timings", "--rmax", "3d", "--bins", "300"])
    os.dup2(saved, 2); os.close(w)
    line = os.read(r, 65536).decode(); os.close(r)
    cli.append(sum(float(v) for k, v in re.findall(r"(\w[\w ()]*?) ([0-9.]+) s", line.split(":", 1)[1])
                   if k.strip() not in ("read", "write")))
    t = time.perf_counter(); granpack.analyse(f, rmax="3d", bins=300); api.append(time.perf_counter() - t)
print(json.dumps({"cli": sorted(cli)[2], "api": sorted(api)[2]}))
"""

FREUD = r"""
import json, sys, time, numpy as np, freud, granpack
f = next(iter(granpack.read(sys.argv[1])))
L = np.asarray(f.box.lengths); d = f.mean_diameter
box = freud.box.Box.from_box(L)
points = np.array(f.positions) - np.asarray(f.box.lo) - L / 2
t = time.perf_counter()
freud.density.RDF(bins=300, r_max=3 * d).compute((box, points))
t_rdf = time.perf_counter() - t
t = time.perf_counter()
freud.order.Steinhardt(l=[4, 6]).compute((box, points), neighbors={"r_max": 1.2 * d, "exclude_ii": True})
t_q = time.perf_counter() - t
print(json.dumps({"rdf": t_rdf, "steinhardt": t_q}))
"""


def cli_once():
    p = subprocess.run(["/usr/bin/time", "-f", "%M", binary, "analyse", dump, "-q", "--timings",
                        "--rmax", "3d", "--bins", "300", "--neighbours", "cutoff:1.2d"],
                       capture_output=True, text=True, check=True)
    line = next(l for l in p.stderr.splitlines() if l.startswith("timings"))
    stages = 0.0
    for item in line.split(":", 1)[1].split(","):
        name, value = item.strip().rsplit(" ", 2)[0], float(item.strip().rsplit(" ", 2)[1])
        if name not in ("read", "write"):
            stages += value
    return stages, int(p.stderr.strip().splitlines()[-1])


def py_once():
    p = subprocess.run(["/usr/bin/time", "-f", "%M", sys.executable, "-c", PY, dump],
                       capture_output=True, text=True, check=True)
    r = json.loads(p.stdout)
    return r["wall"], r["stages"], int(p.stderr.strip().splitlines()[-1]), r["before_kb"]


cli, py, py_stages, cli_mem, py_mem, py_base = [], [], [], [], [], []
for _ in range(5):
    s, m = cli_once()
    cli.append(s)
    cli_mem.append(m)
    w, st, m, b = py_once()
    py_base.append(b)
    py.append(w)
    py_stages.append(st)
    py_mem.append(m)
same = json.loads(subprocess.run([sys.executable, "-c", SAME, dump], capture_output=True,
                                 text=True, check=True).stdout)
fr = json.loads(subprocess.run([sys.executable, "-c", FREUD, dump], capture_output=True,
                               text=True, check=True).stdout)
c, p = statistics.median(cli), statistics.median(py)
print(f"N = {n}: CLI analysis stages {c:.2f} s; granpack.analyse {p:.2f} s "
      f"(its stages {statistics.median(py_stages):.2f} s); ratio {p / c:.3f}")
print(f"same process: CLI code path {same['cli']:.2f} s, granpack.analyse {same['api']:.2f} s; "
      f"ratio {same['api'] / same['cli']:.3f}")
print(f"freud RDF {fr['rdf']:.2f} s + Steinhardt {fr['steinhardt']:.2f} s = "
      f"{fr['rdf'] + fr['steinhardt']:.2f} s; freud / granpack.analyse = "
      f"{(fr['rdf'] + fr['steinhardt']) / p:.1f}x")
print(f"peak memory: CLI {max(cli_mem) / 1024:.0f} MB; Python {max(py_mem) / 1024:.0f} MB, of "
      f"which {min(py_base) / 1024:.0f} MB before the call (interpreter, NumPy, granpack and the "
      f"{32 * n / 1e6:.0f} MB of input arrays, resident); the call added "
      f"{(max(py_mem) - min(py_base)) / 1024:.0f} MB")
