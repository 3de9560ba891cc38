"""granpack against OVITO on one packing, side by side, and the analysis' speed targets
(the "Against OVITO, side by side" table of docs/performance.md).

Usage: python scripts/bench_peers.py GRANPACK_BINARY TEXT_DUMP [RUNS]   (default 3 runs)

TEXT_DUMP is the file of scripts/bench_large.sh (a dense random packing in random order). Each
run measures, one after the other so that the host's load falls on all of them alike:
  granpack analyse FILE --out DIR --timings         the default analysis (g(r) to 3 d in 300
                                                    bins, contacts, q4/q6 within 1.2 d, plain
                                                    and averaged), every output file written
  OVITO, the same analysis on a copy sorted into    scripts/peer_ovito.py analyse; its best
  cells of 1.5 d (row-major)                        case, as a cell-list code reads it
  freud: g(r) and q4/q6 (it has no radii, so no     scripts/peer_freud.py, on the file as it is
  contacts), positions read with numpy
  granpack analyse BINARY_COPY --timings            the frame as a LAMMPS binary dump
  granpack analyse FILE --centres 0.1 --out DIR     one particle in ten as a centre
  granpack analyse FILE --voronoi                   radical Voronoi cells
  OVITO VoronoiAnalysisModifier(use_radii=True)     on the sorted copy
Whole processes are timed from outside, with their peak resident memory (wait4). Before the
runs, OVITO's q4, q6, averaged q4, q6 and contact counts are compared with granpack's, particle
by particle, so that both do the same work. Core time is a stage's wall time times the cores
the process may use (os.sched_getaffinity). Prints a Markdown table: each measure's range over
the runs, its target and whether the median meets it.
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from dumps import read_text, write_cell_sorted, write_lammps_binary

HERE = os.path.dirname(os.path.abspath(__file__))
# The `--timings` stages whose work is the same whatever share of the particles are centres.
FIXED = ("read", "neighbours", "gather", "write")


def run(argv, env=None):
    """Wall seconds, peak resident MB and stderr of one whole process; exits on failure."""
    start = time.perf_counter()
    child = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    stderr = child.stderr.read()
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    if status != 0:
        sys.exit(f"{' '.join(argv)} failed (status {status}):\n{stderr}")
    return wall, usage.ru_maxrss / 1024, stderr


def stages(stderr):
    """The stage times (s) of granpack's `--timings` line."""
    line = next(l for l in stderr.splitlines() if l.startswith("timings frame"))
    pairs = (item.strip().rsplit(" ", 2) for item in line.split(":", 1)[1].split(","))
    return {name: float(seconds) for name, seconds, _unit in pairs}


def compare_with_ovito(granpack, text, sorted_copy, diameter, tmp):
    """The largest differences of OVITO's per-particle results from granpack's, by id."""
    ours, theirs = os.path.join(tmp, "cmp_granpack"), os.path.join(tmp, "cmp_ovito")
    run([granpack, "analyse", text, "--out", ours, "-q"])
    run([sys.executable, os.path.join(HERE, "peer_ovito.py"), "analyse", sorted_copy, repr(diameter), theirs])
    g = np.genfromtxt(os.path.join(ours, "particles.csv"), delimiter=",", names=True)
    # OVITO's xyz columns: id, coordination, q_2..q_6, averaged q_2..q_6.
    o = np.loadtxt(os.path.join(theirs, "particles.txt"), skiprows=2)
    g, o = g[np.argsort(g["id"])], o[np.argsort(o[:, 0])]
    if not np.array_equal(g["id"], o[:, 0]):
        sys.exit("OVITO's particle ids differ from granpack's")
    columns = {"contacts": 1, "q4": 4, "q6": 6, "avg_q4": 9, "avg_q6": 11}
    return {name: float(np.abs(g[name] - o[:, k]).max()) for name, k in columns.items()}, ours


def work(out_dir):
    """Unordered pairs within the g(r) range, and bonds within the q_l cutoff counted as each
    particle's neighbour entries (so each unordered bond twice: the Steinhardt stage sums Y_lm
    over every particle's neighbours)."""
    rdf = np.genfromtxt(os.path.join(out_dir, "rdf.csv"), delimiter=",", names=True)
    particles = np.genfromtxt(os.path.join(out_dir, "particles.csv"), delimiter=",", names=True)
    return rdf["pairs_ordered"].sum() / 2, particles["neighbours"].sum()


def span(values, fmt):
    lo, hi = min(values), max(values)
    return fmt.format(lo) if fmt.format(lo) == fmt.format(hi) else f"{fmt.format(lo)}–{fmt.format(hi)}"


def prepare(granpack, text, tmp):
    """The sorted and binary copies, the per-particle comparison with OVITO and the work's size,
    as a JSON line. It runs in a child process, so that the big arrays it reads never count in
    the measured processes' peak memory (a forked child starts with its parent's pages)."""
    bounds, cols, data = read_text(text)
    diameter = float(2 * data[:, cols.index("radius")].mean())
    write_cell_sorted(os.path.join(tmp, "sorted.dump"), text, bounds, cols, data, 1.5 * diameter)
    write_lammps_binary(os.path.join(tmp, "frame.bin"), bounds, cols, data)
    differences, first_out = compare_with_ovito(granpack, text, os.path.join(tmp, "sorted.dump"), diameter, tmp)
    pairs, bonds = work(first_out)
    print(json.dumps({"n": len(data), "diameter": diameter, "pairs": pairs, "bonds": bonds,
                      "differences": differences}))


def measure_once(granpack, text, tmp, w):
    """One run of every row's processes, one after the other."""
    sorted_copy, binary = os.path.join(tmp, "sorted.dump"), os.path.join(tmp, "frame.bin")
    d, ovito, freud = repr(w["diameter"]), os.path.join(HERE, "peer_ovito.py"), os.path.join(HERE, "peer_freud.py")
    r = {}
    r["gp"], r["gp_mb"], err = run([granpack, "analyse", text, "--out", os.path.join(tmp, "g"), "-q", "--timings"])
    r["stages"] = stages(err)
    r["ov"], r["ov_mb"], _ = run([sys.executable, ovito, "analyse", sorted_copy, d, os.path.join(tmp, "o")])
    r["fr"], _, err = run([sys.executable, freud, text, d, os.path.join(tmp, "f")])
    r["fr_compute"] = float(err.split("freud compute ")[1].split(" s")[0])
    r["bin"] = stages(run([granpack, "analyse", binary, "-q", "--timings"])[2])["read"]
    r["cen"], _, err = run([granpack, "analyse", text, "--centres", "0.1", "--out", os.path.join(tmp, "c"), "-q",
                            "--timings"])
    r["cen_fixed"] = sum(stages(err)[k] for k in FIXED)
    r["vgp"], _, err = run([granpack, "analyse", text, "--voronoi", "-q", "--timings"])
    r["vstage"] = stages(err)["voronoi"]
    r["vov"] = run([sys.executable, ovito, "voronoi", sorted_copy, d])[0]
    return r


def table(runs, w, cores, size_mb):
    """The Markdown rows: (measure, measured range, target, met) where met judges the median."""
    rows = []

    def row(name, values, fmt, unit, target="", ok=None):
        met = None if ok is None else ok(statistics.median(values))
        rows.append((name, span(values, fmt) + unit, target, met))

    col = lambda key: [r[key] for r in runs]
    stage = lambda key: [r["stages"][key] for r in runs]
    ratio = lambda a, b: [x / y for x, y in zip(a, b)]
    row("granpack, whole process with `--out`", col("gp"), "{:.2f}", " s")
    row("OVITO, cell-sorted copy, whole process", col("ov"), "{:.2f}", " s")
    row("freud (no contacts), whole process, numpy's read included", col("fr"), "{:.2f}", " s")
    row("freud's compute alone (RDF, Steinhardt plain and averaged)", col("fr_compute"), "{:.2f}", " s")
    row("freud / granpack", ratio(col("fr"), col("gp")), "{:.1f}", "×")
    row("whole analysis / OVITO", ratio(col("gp"), col("ov")), "{:.2f}", "×", "≤ 0.15×", lambda v: v <= 0.15)
    row("granpack peak memory", [x / 1024 for x in col("gp_mb")], "{:.2f}", " GB", "≤ 0.6 GB", lambda v: v <= 0.6)
    row("OVITO peak memory", [x / 1024 for x in col("ov_mb")], "{:.2f}", " GB")
    row(f"g(r) sweep with the bond list, core time per pair ({w['pairs'] / 1e6:.1f} M pairs)",
        [t * cores / w["pairs"] * 1e9 for t in stage("g(r)")], "{:.0f}", " ns", "≤ 5 ns", lambda v: v <= 5)
    row(f"Steinhardt, core time per bond ({w['bonds'] / 1e6:.1f} M neighbour entries)",
        [t * cores / w["bonds"] * 1e9 for t in stage("steinhardt")], "{:.0f}", " ns", "≤ 20 ns", lambda v: v <= 20)
    row(f"text read ({size_mb:.0f} MB)", [size_mb / t for t in stage("read")], "{:.0f}", " MB/s", "≥ 500 MB/s",
        lambda v: v >= 500)
    row("binary read / text read", ratio(stage("read"), col("bin")), "{:.1f}", "×", "≥ 4×", lambda v: v >= 4)
    row("granpack `--voronoi` stage", col("vstage"), "{:.2f}", " s")
    row("OVITO Voronoi with radii, whole process", col("vov"), "{:.2f}", " s")
    row("`--voronoi` stage / OVITO's whole process", ratio(col("vstage"), col("vov")), "{:.2f}", "×")
    row("`--voronoi`, whole process / OVITO's", ratio(col("vgp"), col("vov")), "{:.2f}", "×", "≤ 0.08×",
        lambda v: v <= 0.08)
    row("`--centres 0.1` against exact, whole process", ratio(col("gp"), col("cen")), "{:.1f}", "× faster", "≥ 4×",
        lambda v: v >= 4)
    row("`--centres 0.1`: its stages that do not shrink with the share (" + ", ".join(FIXED) + ")",
        col("cen_fixed"), "{:.2f}", " s")
    return rows


def main():
    if sys.argv[1] == "--prepare":
        return prepare(*sys.argv[2:5])
    granpack, text = sys.argv[1], sys.argv[2]
    count = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    cores = len(os.sched_getaffinity(0))
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as tmp:
        child = subprocess.run([sys.executable, os.path.abspath(__file__), "--prepare", granpack, text, tmp],
                               capture_output=True, text=True)
        if child.returncode != 0:
            sys.exit(f"preparing the copies failed:\n{child.stderr}")
        w = json.loads(child.stdout)
        runs = []
        for k in range(count):
            print(f"run {k + 1} of {count}", file=sys.stderr, flush=True)
            runs.append(measure_once(granpack, text, tmp, w))
    print(f"{w['n']} spheres, {count} runs, {cores} cores; OVITO's largest differences from granpack, "
          + ", ".join(f"{k} {v:.1e}" for k, v in w["differences"].items()))
    print("| measure | measured | target | met |")
    print("|---|---|---|---|")
    for name, value, target, met in table(runs, w, cores, os.path.getsize(text) / 1e6):
        print(f"| {name} | {value} | {target} | {'' if met is None else ('yes' if met else 'no')} |")
    first = runs[0]["stages"]
    medians = {k: statistics.median(r["stages"][k] for r in runs) for k in first if first[k] > 0}
    print("\ngranpack's stages, medians: " + ", ".join(f"{k} {v:.3f} s" for k, v in medians.items()))


if __name__ == "__main__":
    main()
