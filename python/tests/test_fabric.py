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
each to 1e-10 of the largest entry. Python's `read_contacts`, `Fabric` and `Stress` give the
same numbers, as do granpack's own contact files (`output.contacts`).
"""
import json
import subprocess

import numpy as np
import pytest

import granpack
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


def sym(m):
    """xx yy zz xy xz yz of a symmetric 3 × 3 array (LAMMPS' order)."""
    return [m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]]


def test_python_reads_lammps_contacts_and_gives_its_tensors_and_virial(lammps_run):
    out, (start, moved) = lammps_run
    frames = list(granpack.read(str(out / "atoms.dump")))
    contacts = granpack.read_contacts(str(out / "pairs.dump"), columns=COLUMNS)
    assert [c.timestep for c in contacts] == [0, 20]
    c = contacts[1]
    assert c.force.shape == c.normal_force.shape == (len(c), 3) and c.neighbour_pairs > 0
    fabric = granpack.Fabric().compute(frames[1], c)
    stress = granpack.Stress().compute(frames[1], c)
    assert fabric.contacts == moved[0] == stress.contacts
    tensors = [fabric.contact_tensor, fabric.branch_tensor, fabric.normal_force_tensor, fabric.tangential_force_tensor]
    for k, t in enumerate(tensors):
        assert_close(f"tensor {k}", sym(t), moved[1 + 6 * k : 7 + 6 * k])
    assert_close("stress", sym(stress.tensor), moved[25:31])
    assert stress.volume[1] == "the periodic box"
    # The command line's numbers, bit for bit.
    args = ["analyse", out / "atoms.dump", "--contacts", out / "pairs.dump", "--contact-columns", COLUMNS, "--json", "-q"]
    load = json.loads(run_cli(*args).stdout)["frames"][1]["load"]
    assert sym(stress.tensor) == load["stress"] and stress.q_over_p == load["q_over_p"]
    assert stress.force_distribution["tail_beta"] == load["force_distribution"]["tail_beta"]
    assert stress.sigma1.shape == stress.chain.shape == (len(frames[1]),)
    # Over the radical Voronoi cells, as `--voronoi` does it: the command line's σ₁ again.
    cells = granpack.Stress(voronoi=True).compute(frames[1], c)
    assert stress.particle_volume == "sphere" and cells.particle_volume == "radical Voronoi cell"
    args_v = args + ["--voronoi", "--out", out / "voronoi"]
    run_cli(*args_v)
    table = np.genfromtxt(out / "voronoi" / "particles.csv", delimiter=",", names=True)
    assert np.array_equal(cells.sigma1, table["sigma1"][table["frame"] == 1])
    assert sum(n * k for n, k in stress.chain_lengths) == np.count_nonzero(stress.chain)
    # A dict maps the columns as the string does.
    by_dict = dict(item.split("=") for item in COLUMNS.split(","))
    again = granpack.read_contacts(str(out / "pairs.dump"), columns=by_dict)[1]
    assert np.array_equal(again.force, c.force)
    with pytest.raises(ValueError, match="timestep 0"):
        granpack.Stress().compute(frames[1], contacts[0])
    # Without a contact file: the geometric fabric of step 0.
    geometric = granpack.Fabric(tolerance=0).compute(frames[0])
    assert geometric.contacts == start[0] and geometric.normal_force_tensor is None
    assert_close("contact_tensor", sym(geometric.contact_tensor), start[1:7])
    axes = geometric.principal_axes
    assert np.allclose(axes @ axes.T, np.eye(3), atol=1e-12)
    # 18 equal solid angles: the densities average to the isotropic 1.
    assert geometric.orientation.shape == (18,) and abs(geometric.orientation.mean() - 1) < 1e-12


def test_own_contact_files_read_in_python_as_on_the_command_line(tmp_path):
    sets = ["particles.count=150", "growth.grow_steps=4000", "growth.alpha_target=0.7", "output.milestones=[0.7]", "contact.tangential=history", "contact.friction_coefficient=0.5", "output.contacts=true"]
    granpack.generate(set=sets, out=str(tmp_path))
    atoms, pairs = tmp_path / "phi_0.7.dump", tmp_path / "phi_0.7.contacts.dump"
    (c,) = granpack.read_contacts(str(pairs))
    frame = next(iter(granpack.read(str(atoms))))
    assert c.timestep == frame.timestep and len(c) > 150
    # The tangential part is the rest of the force, square to the normal.
    tangential = c.force - c.normal_force
    assert np.abs(np.einsum("ij,ij->i", tangential, c.normal_force)).max() <= 1e-12 * np.abs(c.force).max() ** 2
    stress = granpack.Stress().compute(frame, c)
    load = json.loads(run_cli("analyse", atoms, "--contacts", pairs, "--json", "-q").stdout)["frames"][0]["load"]
    assert sym(stress.tensor) == load["stress"] and stress.contacts == load["contacts"] == len(c)
