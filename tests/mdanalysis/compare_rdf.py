"""granpack against MDAnalysis on the same dumps.

For each dump: granpack's g(r) (rdf.csv) is compared bin by bin with
MDAnalysis.analysis.rdf.InterRDF(g, g, exclusion_block=(1, 1)) over the same range and bins
(MDAnalysis then normalises by N(N-1)/V like granpack), and the positions MDAnalysis reads are
compared with the ones granpack analysed (particles.csv).

MDAnalysis keeps coordinates in float32. A pair distance that sits on a bin edge to within
float32 rounding (~1e-7 relative) can land in the neighbouring bin. Two measures:
- bins are chosen so that no edge falls on a lattice shell or at the contact distance d
  (e.g. r_max = 2.5 d in 247 bins: edges at multiples of 0.01012 d);
- in a random packing some of the ~10^5 distances still fall within float32 rounding of an
  edge; there the *cumulative* pair counts are compared: they may differ by at most a few pairs
  (MAX_EDGE_PAIRS), and every bin whose count agrees must agree in g to 1e-4 relative.

Usage: python compare_rdf.py GRANPACK_BINARY [EXTRA_DUMP ...]
Extra dumps (e.g. snapshots written by `granpack generate`) are checked like the fixtures, with
r_max = 2.5 d in 247 bins.
Exit status 0 only if every check passes; prints one line per check.
"""
import csv
import os
import subprocess
import sys
import tempfile

import numpy as np
import MDAnalysis as mda
from MDAnalysis.analysis.rdf import InterRDF

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "..", "fixtures")

# Ordered pairs allowed to change bin through float32 rounding at an edge, per file.
MAX_EDGE_PAIRS = 4

# (fixture, r_max in mean diameters, bins)
CASES = [
    ("liggghts_dense_1000.dump", 2.5, 247),  # LIGGGHTS format: %g numbers, trailing spaces, SI metres
    ("dense_2000.dump", 2.5, 247),           # dense random packing, phi = 0.58
    ("gas_1000.dump", 2.5, 247),             # ideal gas
    ("fcc_4.dump", 1.9, 173),                # lattice: shells at 1, 1.414, 1.732 d sit mid-bin (91.0, 128.8, 157.7 bins)
]


def granpack_rdf(binary, path, r_max_d, bins, outdir):
    subprocess.run(
        [binary, "analyse", path, "--rmax", f"{r_max_d}d", "--bins", str(bins), "--out", outdir, "-q", "--positions"],
        check=True,
    )
    with open(os.path.join(outdir, "rdf.csv")) as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(outdir, "particles.csv")) as f:
        parts = list(csv.DictReader(f))
    r_hi = np.array([float(r["r_hi"]) for r in rows])
    g = np.array([float(r["g"]) for r in rows])
    counts = np.array([int(r["pairs_ordered"]) for r in rows])
    pos = {int(p["id"]): (float(p["x"]), float(p["y"]), float(p["z"])) for p in parts}
    radius = np.mean([float(p["radius"]) for p in parts])
    return r_hi[-1], g, counts, pos, radius


def write_tilted_dump(path, n=600, seed=3):
    """Random points in a tilted cell, written as LAMMPS does (numpy here, not granpack):
    `ITEM: BOX BOUNDS xy xz yz pp pp pp` with bounding-box values (LAMMPS "Howto triclinic")."""
    rng = np.random.default_rng(seed)
    lo = np.array([0.5, -1.0, 2.0])
    lx, ly, lz = 9.0, 8.0, 10.0
    xy, xz, yz = 3.5, -2.0, 2.5
    cell = np.array([[lx, 0, 0], [xy, ly, 0], [xz, yz, lz]])
    s = rng.random((n, 3))
    pos = lo + s @ cell
    xlo_b = lo[0] + min(0.0, xy, xz, xy + xz)
    xhi_b = lo[0] + lx + max(0.0, xy, xz, xy + xz)
    ylo_b = lo[1] + min(0.0, yz)
    yhi_b = lo[1] + ly + max(0.0, yz)
    with open(path, "w") as f:
        f.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS xy xz yz pp pp pp\n")
        f.write(f"{float(xlo_b)!r} {float(xhi_b)!r} {float(xy)!r}\n{float(ylo_b)!r} {float(yhi_b)!r} {float(xz)!r}\n{float(lo[2])!r} {float(lo[2] + lz)!r} {float(yz)!r}\n")
        f.write("ITEM: ATOMS id type x y z radius\n")
        for i, p in enumerate(pos):
            f.write(f"{i + 1} 1 {float(p[0])!r} {float(p[1])!r} {float(p[2])!r} 0.25\n")
    return cell, pos


def check_tilted(binary):
    """A tilted box: MDAnalysis reads the same cell and positions from the header granpack reads,
    and both give the same g(r) within the cell's inscribed sphere (where MDAnalysis' minimum
    image is exact)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "tilted.dump")
        cell, pos = write_tilted_dump(path)
        volume = abs(np.linalg.det(cell))
        spacing = min(volume / np.linalg.norm(np.cross(cell[(k + 1) % 3], cell[(k + 2) % 3])) for k in range(3))
        r_max = float(0.45 * spacing)
        bins = 97
        out = os.path.join(tmp, "out")
        subprocess.run(
            [binary, "analyse", path, "--rmax", repr(r_max), "--bins", str(bins), "--out", out, "-q", "--positions"],
            check=True,
        )
        with open(os.path.join(out, "rdf.csv")) as f:
            counts_ours = np.array([int(r["pairs_ordered"]) for r in csv.DictReader(f)])
        with open(os.path.join(out, "particles.csv")) as f:
            ours = {int(p["id"]): (float(p["x"]), float(p["y"]), float(p["z"])) for p in csv.DictReader(f)}
        u = mda.Universe(path, topology_format="LAMMPSDUMP", format="LAMMPSDUMP")
        from MDAnalysis.lib.mdamath import triclinic_vectors
        cell_mda = triclinic_vectors(u.dimensions).astype(np.float64)
        cell_err = float(np.max(np.abs(cell_mda - cell)))
        ids = u.atoms.ids
        ours_pos = np.array([ours[int(i)] for i in ids])
        written = pos[ids.astype(int) - 1]
        # MDAnalysis may move the origin to 0: compare separations from the first atom.
        rel_mda = u.atoms.positions.astype(np.float64) - u.atoms.positions[0].astype(np.float64)
        rel_ours = ours_pos - ours_pos[0]
        pos_err = float(np.max(np.abs(rel_mda - rel_ours)))
        ours_err = float(np.max(np.abs(ours_pos - written)))
        rdf = InterRDF(u.atoms, u.atoms, nbins=bins, range=(0.0, r_max), exclusion_block=(1, 1))
        rdf.run()
        counts_mda = np.rint(rdf.results.count).astype(np.int64)
        cum_diff = int(np.max(np.abs(np.cumsum(counts_mda) - np.cumsum(counts_ours))))
    ok = cell_err < 1e-5 and pos_err < 1e-4 and ours_err < 1e-12 and cum_diff <= MAX_EDGE_PAIRS and counts_ours.sum() > 0
    print(
        f"{'PASS' if ok else 'FAIL'} tilted box (xy xz yz pp pp pp): cell vectors |MDAnalysis - written| = {cell_err:.1e}, "
        f"positions |MDAnalysis - granpack| = {pos_err:.1e}, |granpack - written| = {ours_err:.1e}, "
        f"r_max = {r_max:.3f} in {bins} bins: max cumulative count difference {cum_diff} of {int(counts_ours.sum())} pairs"
    )
    return ok


def main():
    binary = sys.argv[1]
    failures = 0
    cases = [(os.path.join(FIXTURES, name), r, b) for name, r, b in CASES]
    cases += [(os.path.abspath(p), 2.5, 247) for p in sys.argv[2:]]
    for path, r_max_d, bins in cases:
        name = os.path.basename(path)
        with tempfile.TemporaryDirectory() as out:
            r_max, g_ours, counts_ours, pos_ours, radius = granpack_rdf(binary, path, r_max_d, bins, out)
        u = mda.Universe(path, topology_format="LAMMPSDUMP", format="LAMMPSDUMP")
        atoms = u.atoms
        # Positions: MDAnalysis (float32) against granpack (f64), matched by id.
        ids = atoms.ids
        mda_pos = atoms.positions.astype(np.float64)
        ours = np.array([pos_ours[int(i)] for i in ids])
        box = u.dimensions[:3].astype(np.float64)
        # MDAnalysis may shift coordinates by the box origin; compare modulo the box.
        diff = mda_pos - ours
        diff -= np.round(diff / box) * box
        pos_err = np.max(np.abs(diff)) / np.max(box)
        ok_pos = pos_err < 1e-6
        rdf = InterRDF(atoms, atoms, nbins=bins, range=(0.0, r_max), exclusion_block=(1, 1))
        rdf.run()
        g_mda = rdf.results.rdf
        counts_mda = np.rint(rdf.results.count).astype(np.int64)
        cum_diff = int(np.max(np.abs(np.cumsum(counts_mda) - np.cumsum(counts_ours))))
        nz = (g_mda > 0) | (g_ours > 0)
        agree = counts_mda == counts_ours
        both = nz & agree
        rel = np.abs(g_ours[both] - g_mda[both]) / np.maximum(np.abs(g_mda[both]), 1e-300)
        max_rel = float(np.max(rel)) if rel.size else 0.0
        moved = int(np.sum(~agree))
        ok = ok_pos and cum_diff <= MAX_EDGE_PAIRS and max_rel < 1e-4 and moved <= 2 * MAX_EDGE_PAIRS
        failures += not ok
        print(
            f"{'PASS' if ok else 'FAIL'} {name}: N={len(atoms)} bins={bins} r_max={r_max_d} d "
            f"max |g_granpack/g_MDAnalysis - 1| = {max_rel:.2e} over bins with equal counts, "
            f"bins with a float32 edge crossing: {moved}, "
            f"max cumulative count difference: {cum_diff}, max position difference / box: {pos_err:.1e}"
        )
    failures += not check_tilted(binary)
    print(f"{len(cases) + 1 - failures} passed, {failures} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
