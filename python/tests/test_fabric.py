"""The contact fabric and the load against LAMMPS 22 Jul 2025 (`lammps[mpi]` from PyPI, in the
test venv).

A dense periodic packing (fixtures/dense_2000.dump, its radii made polydisperse, 0.45 to 0.55,
so that `compute fabric radius` sees contacts of several sizes) is read into LAMMPS with random
velocities and run for 20 steps of `gran/hooke/history`, so that the contacts carry tangential
forces. At steps 0 and 20 LAMMPS evaluates `compute fabric radius contact branch force/normal
force/tangential` and the pair virial (`compute pressure NULL virial`), and dumps the atoms and
every neighbour pair's forces (`dump local`) at full precision.
- `granpack analyse --fabric` of the atom dump alone (geometric contacts) gives LAMMPS' contact
  count and its `contact` and `branch` tensors;
- with `--contacts` the dump local's forces give all four tensors, and the Love–Weber stress
  equals the virial over the volume, component by component;
each to 1e-10 of the largest entry.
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
velocity all create 0.5 1 loop geom
pair_style gran/hooke/history 2000.0 NULL 50.0 NULL 0.5 0
pair_coeff * *
neighbor 0.2 bin
timestep 0.001
compute pi all property/local patom1 patom2
compute pf all pair/local dist fx fy fz p1 p2 p3 p4
compute fab all fabric radius contact branch force/normal force/tangential
compute virial all pressure NULL virial
thermo_style custom step c_fab c_fab[*] c_virial[*]
thermo_modify norm no format float %.17g
thermo 20
dump atoms all custom 20 atoms.dump id type radius x y z
dump_modify atoms format float %.17g
dump pairs all local 20 pairs.dump index c_pi[1] c_pi[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6] c_pf[7] c_pf[8]
dump_modify pairs format float %.17g
run 20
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


# gran styles' pair/local: fx fy fz are the normal force on the first particle, p1–p3 the
# tangential (dist is c_pf[1]).
COLUMNS = "id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],fny=c_pf[3],fnz=c_pf[4],ftx=c_pf[5],fty=c_pf[6],ftz=c_pf[7]"


def lammps_rows(log):
    """The thermo rows at steps 0 and 20, each: compute fabric's scalar (the contacts; lj units
    divide extensive thermo values by N unless `norm no`), its vector (6 entries per tensor, xx
    yy zz xy xz yz, in the order asked), then the virial's six components."""
    rows = log.read_text().splitlines()
    head = next(i for i, l in enumerate(rows) if l.split()[:1] == ["Step"])
    return [np.array([float(v) for v in rows[head + k].split()[1:]]) for k in (1, 2)]


def assert_close(name, ours, theirs):
    ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs)
    scale = np.abs(theirs).max()
    assert scale > 1e-4, (name, theirs)
    assert np.abs(ours - theirs).max() <= 1e-10 * scale, (name, ours, theirs)


@pytest.fixture(scope="module")
def lammps_run(tmp_path_factory):
    assert LMP.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    out = tmp_path_factory.mktemp("fabric")
    polydisperse_packing(out / "packing.data")
    (out / "in.fabric").write_text(DECK)
    cmd = [str(LMP), "-in", "in.fabric", "-log", "log.lammps", "-screen", "none"]
    p = subprocess.run(cmd, cwd=out, env=lammps_env(), capture_output=True, text=True)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    return out, lammps_rows(out / "log.lammps")


def test_fabric_tensors_are_lammps_compute_fabric(lammps_run):
    out, (start, _) = lammps_run
    # LAMMPS counts a pair closer than r_i + r_j; granpack with no tolerance, closer or equal.
    args = ["analyse", out / "atoms.dump", "--frames", "0", "--fabric", "--contact-tolerance", "0", "--json", "-q"]
    fabric = json.loads(run_cli(*args).stdout)["frames"][0]["fabric"]
    assert start[0] > 3000 and fabric["contacts"] == start[0]
    assert_close("contact_tensor", fabric["contact_tensor"], start[1:7])
    assert_close("branch_tensor", fabric["branch_tensor"], start[7:13])


def test_contact_forces_give_lammps_force_tensors_and_virial(lammps_run):
    out, (_, moved) = lammps_run
    args = ["analyse", out / "atoms.dump", "--contacts", out / "pairs.dump", "--contact-columns", COLUMNS, "--json", "-q"]
    record = json.loads(run_cli(*args).stdout)["frames"][1]
    assert record["timestep"] == 20
    fabric, load = record["fabric"], record["load"]
    assert fabric["contacts"] == moved[0] == load["contacts"] and load["neighbour_pairs"] > 0
    names = ["contact_tensor", "branch_tensor", "normal_force_tensor", "tangential_force_tensor"]
    for k, name in enumerate(names):
        assert_close(name, fabric[name], moved[1 + 6 * k : 7 + 6 * k])
    assert_close("stress", load["stress"], moved[25:31])
    assert abs(load["pressure"] - moved[25:28].mean()) <= 1e-10 * load["pressure"]
