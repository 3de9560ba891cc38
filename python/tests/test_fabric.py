"""The contact fabric against LAMMPS 22 Jul 2025 (`lammps[mpi]` from PyPI, in the test venv).

A dense periodic packing (fixtures/dense_2000.dump, its radii made polydisperse, 0.45 to 0.55,
so that `compute fabric radius` sees contacts of several sizes) is read into LAMMPS, which
evaluates `compute fabric radius contact branch` on it with `run 0` and dumps the atoms at
full precision. `granpack analyse --fabric` of that dump gives the same contact count and the
same `contact` and `branch` tensors to 1e-10 of each tensor's largest entry.
"""
import json
import subprocess

import numpy as np
import pytest

from conftest import FIXTURES, run_cli
from test_lammps import LMP, lammps_env

DECK = """\
units lj
atom_style sphere
boundary p p p
newton off
comm_modify vel yes
read_data packing.data
pair_style gran/hooke/history 2000.0 NULL 50.0 NULL 0.5 0
pair_coeff * *
neighbor 0.2 bin
compute fab all fabric radius contact branch
thermo_style custom step c_fab c_fab[*]
thermo_modify norm no format float %.17g
dump atoms all custom 1 atoms.dump id type radius x y z
dump_modify atoms format float %.17g
run 0
"""


def polydisperse_packing(path):
    """dense_2000's centres and box, each radius drawn from 0.45 to 0.55 (seeded), as a LAMMPS
    data file (atom_style sphere: id type diameter density x y z)."""
    lines = (FIXTURES / "dense_2000.dump").read_text().splitlines()
    n = int(lines[3])
    lo, hi = map(float, lines[5].split())
    atoms = np.array([[float(v) for v in l.split()] for l in lines[9 : 9 + n]])
    radii = np.random.default_rng(1).uniform(0.45, 0.55, n)
    out = ["LAMMPS data file: dense_2000 with polydisperse radii", "", f"{n} atoms", "1 atom types"]
    out += [f"{lo!r} {hi!r} {a}lo {a}hi" for a in "xyz"]
    out += ["", "Atoms # sphere", ""]
    for (i, _t, x, y, z, *_), r in zip(atoms, radii):
        out.append(f"{int(i)} 1 {2 * r:.17g} 1.0 {x:.17g} {y:.17g} {z:.17g}")
    path.write_text("\n".join(out) + "\n")


def lammps_fabric(log):
    """The thermo row of `run 0`: step, then compute fabric's scalar (the contacts; lj units
    divide extensive thermo values by N unless `norm no`) and its vector (6 entries per tensor,
    xx yy zz xy xz yz)."""
    rows = log.read_text().splitlines()
    head = next(i for i, l in enumerate(rows) if l.split()[:1] == ["Step"])
    return np.array([float(v) for v in rows[head + 1].split()[1:]])


@pytest.fixture(scope="module")
def lammps_run(tmp_path_factory):
    assert LMP.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    out = tmp_path_factory.mktemp("fabric")
    polydisperse_packing(out / "packing.data")
    (out / "in.fabric").write_text(DECK)
    cmd = [str(LMP), "-in", "in.fabric", "-log", "log.lammps", "-screen", "none"]
    p = subprocess.run(cmd, cwd=out, env=lammps_env(), capture_output=True, text=True)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    return out, lammps_fabric(out / "log.lammps")


def test_fabric_tensors_are_lammps_compute_fabric(lammps_run):
    out, lammps = lammps_run
    # LAMMPS counts a pair closer than r_i + r_j; granpack with no tolerance, closer or equal.
    record = json.loads(run_cli("analyse", out / "atoms.dump", "--fabric", "--contact-tolerance", "0", "--json", "-q").stdout)
    fabric = record["frames"][0]["fabric"]
    contacts, contact, branch = lammps[0], lammps[1:7], lammps[7:13]
    assert contacts > 3000 and fabric["contacts"] == contacts
    for name, theirs in [("contact_tensor", contact), ("branch_tensor", branch)]:
        ours = np.array(fabric[name])
        scale = np.abs(theirs).max()
        assert scale > 1e-4, (name, theirs)
        assert np.abs(ours - theirs).max() <= 1e-10 * scale, (name, ours, theirs)
