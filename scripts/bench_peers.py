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


def main():
    if sys.argv[1] == "--prepare":
        return prepare(*sys.argv[2:5])
    granpack, text = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    cores = len(os.sched_getaffinity(0))
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as tmp:
        child = subprocess.run([sys.executable, os.path.abspath(__file__), "--prepare", granpack, text, tmp],
                               capture_output=True, text=True)
        if child.returncode != 0:
            sys.exit(f"preparing the copies failed:\n{child.stderr}")
        w = json.loads(child.stdout)
        diameter, pairs, bonds = w["diameter"], w["pairs"], w["bonds"]
        sorted_copy, binary = os.path.join(tmp, "sorted.dump"), os.path.join(tmp, "frame.bin")
        m = {k: [] for k in ("gp", "gp_mb", "ov", "ov_mb", "fr", "fr_compute", "read", "grt", "st", "bin", "cen", "cen_fixed", "vgp", "vstage",
                              "vov")}
        gp_stages = []
        for k in range(runs):
            print(f"run {k + 1} of {runs}", file=sys.stderr, flush=True)
            wall, mb, err = run([granpack, "analyse", text, "--out", os.path.join(tmp, "g"), "-q", "--timings"])
            s = stages(err)
            gp_stages.append(s)
            m["gp"].append(wall), m["gp_mb"].append(mb), m["read"].append(s["read"])
            m["grt"].append(s["g(r)"]), m["st"].append(s["steinhardt"])
            wall, mb, _ = run([sys.executable, os.path.join(HERE, "peer_ovito.py"), "analyse", sorted_copy,
                               repr(diameter), os.path.join(tmp, "o")])
            m["ov"].append(wall), m["ov_mb"].append(mb)
            wall, _, err = run([sys.executable, os.path.join(HERE, "peer_freud.py"), text, repr(diameter),
                                os.path.join(tmp, "f")])
            m["fr"].append(wall), m["fr_compute"].append(float(err.split("freud compute ")[1].split(" s")[0]))
            m["bin"].append(stages(run([granpack, "analyse", binary, "-q", "--timings"])[2])["read"])
            wall, _, err = run([granpack, "analyse", text, "--centres", "0.1", "--out", os.path.join(tmp, "c"),
                                "-q", "--timings"])
            s = stages(err)
            m["cen"].append(wall), m["cen_fixed"].append(sum(s[k] for k in FIXED))
            wall, _, err = run([granpack, "analyse", text, "--voronoi", "-q", "--timings"])
            m["vgp"].append(wall), m["vstage"].append(stages(err)["voronoi"])
            m["vov"].append(run([sys.executable, os.path.join(HERE, "peer_ovito.py"), "voronoi", sorted_copy,
                                 repr(diameter)])[0])
    size_mb = os.path.getsize(text) / 1e6
    ratio = lambda a, b: [x / y for x, y in zip(m[a], m[b])]
    rows = [
        ("granpack, whole process with `--out`", span(m["gp"], "{:.2f}") + " s", "", None),
        ("OVITO, cell-sorted copy, whole process", span(m["ov"], "{:.2f}") + " s", "", None),
        ("freud (no contacts), whole process, numpy's read included", span(m["fr"], "{:.2f}") + " s", "", None),
        ("freud's compute alone (RDF, Steinhardt plain and averaged)", span(m["fr_compute"], "{:.2f}") + " s", "",
         None),
        ("freud / granpack", span(ratio("fr", "gp"), "{:.1f}") + "×", "", None),
        ("whole analysis / OVITO", span(ratio("gp", "ov"), "{:.2f}") + "×", "≤ 0.15×",
         statistics.median(ratio("gp", "ov")) <= 0.15),
        ("granpack peak memory", span([x / 1024 for x in m["gp_mb"]], "{:.2f}") + " GB", "≤ 0.6 GB",
         statistics.median(m["gp_mb"]) <= 0.6 * 1024),
        ("OVITO peak memory", span([x / 1024 for x in m["ov_mb"]], "{:.2f}") + " GB", "", None),
        (f"g(r) sweep with the bond list, core time per pair ({pairs / 1e6:.1f} M pairs)",
         span([t * cores / pairs * 1e9 for t in m["grt"]], "{:.0f}") + " ns", "≤ 5 ns",
         statistics.median(m["grt"]) * cores / pairs * 1e9 <= 5),
        (f"Steinhardt, core time per bond ({bonds / 1e6:.1f} M neighbour entries)",
         span([t * cores / bonds * 1e9 for t in m["st"]], "{:.0f}") + " ns", "≤ 20 ns",
         statistics.median(m["st"]) * cores / bonds * 1e9 <= 20),
        (f"text read ({size_mb:.0f} MB)", span([size_mb / t for t in m["read"]], "{:.0f}") + " MB/s",
         "≥ 500 MB/s", size_mb / statistics.median(m["read"]) >= 500),
        ("binary read / text read", span(ratio("read", "bin"), "{:.1f}") + "×", "≥ 4×",
         statistics.median(ratio("read", "bin")) >= 4),
        ("granpack `--voronoi` stage", span(m["vstage"], "{:.2f}") + " s", "", None),
        ("OVITO Voronoi with radii, whole process", span(m["vov"], "{:.2f}") + " s", "", None),
        ("`--voronoi` stage / OVITO's whole process", span(ratio("vstage", "vov"), "{:.2f}") + "×", "", None),
        ("`--voronoi`, whole process / OVITO's", span(ratio("vgp", "vov"), "{:.2f}") + "×", "≤ 0.08×",
         statistics.median(ratio("vgp", "vov")) <= 0.08),
        ("`--centres 0.1` against exact, whole process", span(ratio("gp", "cen"), "{:.1f}") + "× faster",
         "≥ 4×", statistics.median(ratio("gp", "cen")) >= 4),
        ("`--centres 0.1`: its stages that do not shrink with the share (" + ", ".join(FIXED) + ")",
         span(m["cen_fixed"], "{:.2f}") + " s", "", None),
    ]
    print(f"{w['n']} spheres, {runs} runs, {cores} cores; OVITO's largest differences from granpack, "
          + ", ".join(f"{k} {v:.1e}" for k, v in w["differences"].items()))
    print("| measure | measured | target | met |")
    print("|---|---|---|---|")
    for name, value, target, met in rows:
        print(f"| {name} | {value} | {target} | {'' if met is None else ('yes' if met else 'no')} |")
    medians = {k: statistics.median(s[k] for s in gp_stages) for k in gp_stages[0] if gp_stages[0][k] > 0}
    print("\ngranpack's stages, medians: " + ", ".join(f"{k} {v:.3f} s" for k, v in medians.items()))


if __name__ == "__main__":
    main()
