"""A LAMMPS-style contact file (`dump local`) for an atom dump: every pair closer than 1.1 times
r_i + r_j, as LAMMPS lists its neighbour pairs, the touching ones pressed with a Hooke force
k·δ along the branch (k = 1) and the others written with zero force, in the columns of
`compute property/local patom1 patom2` and `compute pair/local dist fx fy fz p1 p2 p3 p4`.

Usage: python scripts/make_contacts.py ATOMS.dump PAIRS.dump (a periodic box; numpy, scipy)."""
import sys

import numpy as np
from scipy.spatial import cKDTree

atoms, out = sys.argv[1], sys.argv[2]
with open(atoms) as f:
    head = [next(f) for _ in range(9)]
n = int(head[3])
lo_hi = np.array([[float(v) for v in head[5 + k].split()[:2]] for k in range(3)])
cols = head[8].split()[2:]
data = np.loadtxt(atoms, skiprows=9, max_rows=n)
c = {name: k for k, name in enumerate(cols)}
ids = data[:, c["id"]].astype(np.int64)
x = data[:, [c["x"], c["y"], c["z"]]] - lo_hi[:, 0]
r = data[:, c["radius"]]
length = lo_hi[:, 1] - lo_hi[:, 0]
x = np.mod(x, length)
pairs = cKDTree(x, boxsize=length).query_pairs(1.1 * 2 * r.max(), output_type="ndarray")
i, j = pairs[:, 0], pairs[:, 1]
d = x[i] - x[j]
d -= length * np.round(d / length)
dist = np.linalg.norm(d, axis=1)
sigma = r[i] + r[j]
keep = dist < 1.1 * sigma
i, j, d, dist, sigma = i[keep], j[keep], d[keep], dist[keep], sigma[keep]
overlap = np.clip(sigma - dist, 0.0, None)
force = d / dist[:, None] * overlap[:, None]
m = len(i)
table = np.column_stack([np.arange(1, m + 1), ids[i], ids[j], dist, force, np.zeros((m, 3)), np.zeros(m)])
with open(out, "w") as f:
    f.write(f"ITEM: TIMESTEP\n{head[1].strip()}\nITEM: NUMBER OF ENTRIES\n{m}\nITEM: BOX BOUNDS pp pp pp\n")
    f.write("".join(head[5:8]))
    f.write("ITEM: ENTRIES index c_pi[1] c_pi[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6] c_pf[7] c_pf[8]\n")
    np.savetxt(f, table, fmt=["%d", "%d", "%d"] + ["%.10g"] * 8)
print(f"{out}: {m} entries, {(overlap > 0).sum()} touching")
