"""OVITO's side of scripts/bench_peers.py, run as its own process so that its wall time and
peak memory are those of a whole process, as granpack's are.

  python scripts/peer_ovito.py analyse FILE D OUTDIR   g(r) to 3 d in 300 bins, contacts,
      q4/q6 within 1.2 d, plain and averaged; the per-particle table and g(r) written to OUTDIR
  python scripts/peer_ovito.py voronoi FILE D          radical Voronoi cells (radii used)

D is the mean diameter in the file's units. The granpack command each mirrors is in
scripts/bench_peers.py."""
import os
import sys

import numpy as np

from ovito.io import export_file, import_file
from ovito.modifiers import (
    CoordinationAnalysisModifier,
    SteinhardtParametersModifier,
    VoronoiAnalysisModifier,
)

mode, path, d = sys.argv[1], sys.argv[2], float(sys.argv[3])
pipeline = import_file(path)
if mode == "analyse":
    out = sys.argv[4]
    os.makedirs(out, exist_ok=True)
    rdf = CoordinationAnalysisModifier(cutoff=3 * d, number_of_bins=300)
    pipeline.modifiers.append(rdf)
    # granpack's contact test for equal spheres: |r_ij| <= d (1 + 1e-6).
    pipeline.modifiers.append(CoordinationAnalysisModifier(cutoff=d * (1 + 1e-6), number_of_bins=2))
    steinhardt = SteinhardtParametersModifier(max_l=6, compute_averaged=True)
    steinhardt.neighbor_mode = SteinhardtParametersModifier.NeighborMode.Cutoff
    steinhardt.cutoff = 1.2 * d
    pipeline.modifiers.append(steinhardt)
    data = pipeline.compute()
    export_file(data, os.path.join(out, "particles.txt"), "xyz",
                columns=["Particle Identifier", "Coordination", "Steinhardt", "Smooth Steinhardt"])
    export_file(data, os.path.join(out, "rdf.txt"), "txt/table", key="coordination-rdf")
elif mode == "voronoi":
    pipeline.modifiers.append(VoronoiAnalysisModifier(use_radii=True))
    data = pipeline.compute()
    print(f"volumes sum to {np.asarray(data.particles['Atomic Volume']).sum():.6g}")
else:
    sys.exit(f"unknown mode {mode!r}: expected analyse or voronoi")
