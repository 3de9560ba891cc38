"""freud's side of scripts/bench_peers.py, run as its own process: the positions read from the
text dump with numpy, then g(r) to 3 d in 300 bins (`freud.density.RDF`) and q4/q6 within
1.2 d, plain and averaged (`freud.order.Steinhardt`), the per-particle values written to
OUTDIR. freud has no radii, so no contacts. Prints its compute time alone.

  python scripts/peer_freud.py FILE D OUTDIR"""
import os
import sys
import time

import freud
import numpy as np

from dumps import read_text

path, d, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
bounds, cols, data = read_text(path)
lengths = bounds[:, 1] - bounds[:, 0]
points = data[:, [cols.index(c) for c in ("x", "y", "z")]] - bounds[:, 0] - lengths / 2
start = time.perf_counter()
system = (freud.box.Box.from_box(lengths), points)
rdf = freud.density.RDF(bins=300, r_max=3 * d).compute(system)
query = {"mode": "ball", "r_max": 1.2 * d, "exclude_ii": True}
plain = freud.order.Steinhardt([4, 6]).compute(system, neighbors=query)
q = plain.particle_order.copy()
averaged = freud.order.Steinhardt([4, 6], average=True).compute(system, neighbors=query)
print(f"freud compute {time.perf_counter() - start:.2f} s", file=sys.stderr)
os.makedirs(out, exist_ok=True)
np.savetxt(os.path.join(out, "rdf.txt"), np.column_stack([rdf.bin_centers, rdf.rdf]))
np.savetxt(os.path.join(out, "particles.txt"), np.column_stack([data[:, cols.index("id")], q,
                                                                 averaged.particle_order]))
