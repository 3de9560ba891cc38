"""`granpack export lammps` against granpack's own engine, on LAMMPS from PyPI (`lammps[mpi]`,
installed by scripts/test.sh into the test venv: `lmp` and MPICH's `mpirun` in its bin).

The reference scene (1000 spheres grown from φ 1e-4 to 0.8 in 50 000 steps, Hertz, e = 0.5)
from seeds 1 to 5 on both engines (five rather than three: with three, one of the six
comparisons came to 3.6 standard errors), and seed 1 on two LAMMPS ranks; and the same scene
with friction μ = 0.5 from seeds 1 to 3:
- every milestone dump's nominal φ equals the schedule's (the built-in snapshot's) to 1e-12;
- at φ ≥ 0.6, the mean over the seeds of Z and of the mean overlap δ/d agree between the
  engines within four standard errors of the difference (from the two engines' seed-to-seed
  spread; everything is deterministic, so the check never flickers), and two ranks agree with
  one within four built-in seed-to-seed standard deviations.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import run_cli

VENV_BIN = Path(sys.executable).parent
LMP = VENV_BIN / "lmp"
MPIRUN = VENV_BIN / "mpirun"
SEEDS = [1, 2, 3, 4, 5]
CHECKED = ["0.6", "0.7", "0.8"]
MILESTONES = ["0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8"]


def lammps_env():
    env = dict(os.environ)
    # The wheel's binary finds its MPI and LAMMPS libraries there.
    env["LD_LIBRARY_PATH"] = str(VENV_BIN.parent / "lib") + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    return env


def metrics(dump):
    frame = json.loads(run_cli("analyse", dump, "--json", "-q").stdout)["frames"][0]
    return frame["phi_nominal"], frame["contacts"]["z_mean"], frame["contacts"]["mean_overlap_over_d"]


def run_lammps(out, seed, ranks, *scene):
    run_cli("export", "lammps", "--seed", seed, "--out", out, "-q", *scene)
    cmd = [str(LMP), "-in", "in.granpack", "-log", "log.lammps", "-screen", "none"]
    if ranks > 1:
        cmd = [str(MPIRUN), "-np", str(ranks), *cmd]
    p = subprocess.run(cmd, cwd=out, env=lammps_env(), capture_output=True, text=True)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:] + (out / "log.lammps").read_text()[-2000:]
    return {m: metrics(out / f"phi_{m}.dump") for m in MILESTONES}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    assert LMP.is_file() and MPIRUN.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    tmp = tmp_path_factory.mktemp("lammps")
    builtin, schedule, lammps = {}, {}, {}
    for s in SEEDS:
        out = tmp / f"granpack_{s}"
        run_cli("generate", "-q", "--seed", s, "--out", out)
        builtin[s] = {m: metrics(out / f"phi_{m}.dump") for m in MILESTONES}
        schedule[s] = {m: json.loads((out / f"phi_{m}.json").read_text())["volume_fraction"] for m in MILESTONES}
        lammps[s] = run_lammps(tmp / f"lammps_{s}", s, 1)
    two_ranks = run_lammps(tmp / "lammps_1_np2", 1, 2)
    return builtin, schedule, lammps, two_ranks


def test_milestones_have_the_schedules_volume_fraction(runs):
    builtin, schedule, lammps, two_ranks = runs
    for s in SEEDS:
        for m in MILESTONES:
            exact = schedule[s][m]
            assert abs(builtin[s][m][0] - exact) <= 1e-12 * exact
            assert abs(lammps[s][m][0] - exact) <= 1e-12 * exact, (s, m, lammps[s][m][0], exact)
    for m in MILESTONES:
        assert abs(two_ranks[m][0] - schedule[1][m]) <= 1e-12 * schedule[1][m]


def test_lammps_packings_are_granpacks_within_the_seed_spread(runs):
    builtin, _, lammps, two_ranks = runs
    for m in CHECKED:
        for k, name in [(1, "Z"), (2, "mean delta/d")]:
            g = np.array([builtin[s][m][k] for s in SEEDS])
            l = np.array([lammps[s][m][k] for s in SEEDS])
            se = np.sqrt((g.var(ddof=1) + l.var(ddof=1)) / len(SEEDS))
            diff = abs(l.mean() - g.mean())
            print(f"phi {m} {name}: granpack {g.mean():.5f} ± {g.std(ddof=1):.5f}, LAMMPS {l.mean():.5f} ± {l.std(ddof=1):.5f}, difference {diff / se:.2f} standard errors")
            assert diff <= 4 * se, (m, name, g, l)
            # One rank against two, same seed.
            assert abs(two_ranks[m][k] - lammps[1][m][k]) <= 4 * g.std(ddof=1), (m, name)
    # Not trivially true: the packings are dense and in contact.
    assert np.mean([lammps[s]["0.8"][1] for s in SEEDS]) > 8.5


def granpack_with_lammps(*args):
    from conftest import BIN

    return subprocess.run([str(BIN), *map(str, args)], env=lammps_env(), capture_output=True, text=True)


def test_run_engine_lammps_gives_the_builtin_table_and_resumes(tmp_path):
    import csv

    common = ["--model", "hertz", "--restitution", "0.5", "--seeds", "2", "--set", "particles.count=300"]
    run_cli("run", *common, "-q", "--out", tmp_path / "granpack")
    p = granpack_with_lammps("run", "--engine", "lammps", "--lammps", LMP, *common, "--out", tmp_path / "lammps")
    assert p.returncode == 0, p.stderr
    tables = {}
    for name in ["granpack", "lammps"]:
        with open(tmp_path / name / "metrics.csv", newline="") as f:
            tables[name] = list(csv.reader(f))
    g, l = tables["granpack"], tables["lammps"]
    assert g[0] == l[0] and len(g) == len(l) == 1 + 2 * len(MILESTONES)
    engine = g[0].index("engine")
    assert {r[engine] for r in g[1:]} == {"granpack"} and {r[engine] for r in l[1:]} == {"lammps"}
    # The same milestones and exact volume fractions, whichever engine grew them.
    for col in ["run", "milestone", "step", "phi"]:
        c = g[0].index(col)
        assert [r[c] for r in g[1:]] == [r[c] for r in l[1:]], col
    charts = lambda name: sorted(q.name for q in (tmp_path / name / "charts").iterdir())
    assert charts("granpack") == charts("lammps") and "z_mean_hertz.png" in charts("lammps")
    run_json = json.loads(next((tmp_path / "lammps" / "runs").iterdir()).joinpath("run.json").read_text())
    assert run_json["lammps"].startswith("LAMMPS (")
    again = granpack_with_lammps("run", "--engine", "lammps", "--lammps", LMP, *common, "--out", tmp_path / "lammps")
    assert again.returncode == 0 and "2 skipped as complete" in again.stderr, again.stderr
    # A LAMMPS that fails (a package it does not have) stops that run with its log's last lines.
    bad = granpack_with_lammps("run", "--engine", "lammps", "--lammps", f"{LMP} -sf gpu", *common, "--out", tmp_path / "bad")
    assert bad.returncode == 1 and "LAMMPS failed" in bad.stderr and "ERROR" in bad.stderr, bad.stderr


FRICTION = ["--set", "contact.tangential=history", "--set", "contact.friction_coefficient=0.5"]
LOGNORMAL = ["--set", 'particles.radius_distribution={kind="lognormal", median_m=2e-6, sigma=0.3, min_m=1.2e-6}']
SCENE_SEEDS = [1, 2, 3]


def both_engines(tmp, scene, deck_has, seeds=SCENE_SEEDS):
    assert LMP.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    builtin, schedule, lammps = {}, {}, {}
    for s in seeds:
        out = tmp / f"granpack_{s}"
        run_cli("generate", "-q", "--seed", s, "--out", out, *scene)
        builtin[s] = {m: metrics(out / f"phi_{m}.dump") for m in MILESTONES}
        schedule[s] = {m: json.loads((out / f"phi_{m}.json").read_text())["volume_fraction"] for m in MILESTONES}
        lammps[s] = run_lammps(tmp / f"lammps_{s}", s, 1, *scene)
        deck = (tmp / f"lammps_{s}" / "in.granpack").read_text()
        for line in deck_has:
            assert line in deck, line
    return builtin, schedule, lammps


def compare(runs, label, overlap_tolerance, seeds=SCENE_SEEDS, checked=CHECKED, sigmas=4):
    """Exact φ at every milestone; at the `checked` milestones, Z within `sigmas` standard
    errors of the difference and the mean overlap within `sigmas` standard errors or
    `overlap_tolerance` (relative) of a modelled systematic difference, whichever is larger."""
    builtin, schedule, lammps = runs
    for s in seeds:
        for m in MILESTONES:
            assert abs(lammps[s][m][0] - schedule[s][m]) <= 1e-12 * schedule[s][m], (s, m)
    n = len(seeds)
    for m in checked:
        for k, name in [(1, "Z"), (2, "mean delta/d")]:
            g = np.array([builtin[s][m][k] for s in seeds])
            l = np.array([lammps[s][m][k] for s in seeds])
            se = np.sqrt((g.var(ddof=1) + l.var(ddof=1)) / n)
            diff = abs(l.mean() - g.mean())
            print(f"{label}, phi {m} {name}: granpack {g.mean():.5f} ± {g.std(ddof=1):.5f}, LAMMPS {l.mean():.5f} ± {l.std(ddof=1):.5f}, difference {diff / se:.2f} standard errors")
            if k == 1:
                assert diff <= sigmas * se, (m, name, g, l)
            else:
                assert diff <= max(sigmas * se, overlap_tolerance * g.mean()), (m, name, g, l)
    return lammps


def test_frictional_scene_on_lammps_is_granpacks_within_the_seed_spread(tmp_path):
    """μ = 0.5: LAMMPS' `tangential mindlin` (with LIGGGHTS' tangential damping) against
    granpack's LIGGGHTS `tangential history`, seeds 1–3. The mean overlap differs
    systematically by 1–2 % (LAMMPS 0.0615 against 0.0628 at φ 0.7, 3.7 standard errors): the
    models differ where docs/physics.md says (LAMMPS tests the damped tangential force against
    the Coulomb limit and rescales the rotated history), so 3 % is allowed."""
    runs = both_engines(tmp_path, FRICTION, ["tangential mindlin NULL", "fix integrate all nve/sphere"])
    lammps = compare(runs, "mu 0.5", 0.03)
    # Friction shows: far fewer contacts at 0.8 than without (9.0 on the reference scene).
    assert np.mean([lammps[s]["0.8"][1] for s in SCENE_SEEDS]) < 8.2


def test_mindlin_on_granpack_is_lammps_mindlin_within_the_seed_spread(tmp_path):
    """μ = 0.5 with `tangential = "mindlin"`: granpack's policy is the law the deck runs, so Z
    and the mean overlap agree within three standard errors at every milestone φ 0.1–0.8, with
    no allowance for a model difference, seeds 1–5."""
    mindlin = [*FRICTION, "--set", "contact.tangential=mindlin"]
    seeds = [1, 2, 3, 4, 5]
    runs = both_engines(tmp_path, mindlin, ["tangential mindlin NULL", "the same law on both engines"], seeds)
    compare(runs, "mindlin mu 0.5", 0.0, seeds, MILESTONES, 3)


def test_polydisperse_scene_on_lammps_is_granpacks_within_the_seed_spread(tmp_path):
    """Lognormal sizes (σ 0.3): each sphere's initial radius stored in LAMMPS and `set` to
    2 b_i s_k after every growth event, seeds 1–3; Z within four standard errors, the mean
    overlap within 5 % (the half kick of each growth step sees the old sizes on LAMMPS)."""
    runs = both_engines(tmp_path, LOGNORMAL, ["fix initial_radius all store/state 0 radius", "set group all diameter v_d"])
    lammps = compare(runs, "lognormal", 0.05)
    # The sizes really differ in the dumps LAMMPS wrote.
    radii = np.loadtxt(next((tmp_path / "lammps_1").glob("phi_0.8.dump")), skiprows=9)[:, 8]
    assert radii.max() / radii.min() > 2.0


# A 12 d × 12 d box, periodic in x and y, floor and lid, 1000 spheres of 2 mm in 4 batches:
# the built-in pour-box made small enough for three seeds on each engine in CI.
SMALL_POUR = [
    "--set", "particles.count=1000",
    "--set", "box.lo_m=[-0.012,-0.012,0.0]", "--set", "box.hi_m=[0.012,0.012,0.019]",
    "--set", 'walls=[{kind="plane", point_m=[0.0,0.0,0.0], normal=[0.0,0.0,1.0]}, '
             '{kind="plane", point_m=[0.0,0.0,0.019], normal=[0.0,0.0,-1.0]}]',
    "--set", "insertion.region_lo_m=[-0.012,-0.012,0.008]",
    "--set", "insertion.region_hi_m=[0.012,0.012,0.0175]",
    "--set", "insertion.batch=250",
    # The same pour as the deck: fix pour's interval (the fall time through the region), its
    # insertion speeds, and LAMMPS' tangential law.
    "--set", "insertion.every_steps=920", "--set", "insertion.fallen_from_top=true",
    "--set", "contact.tangential=mindlin",
]


def bed(dump, profile_to):
    """The settled bed's φ, Z with the floor's contacts, mean q6, and φ in 2 d slices from the
    floor to `profile_to` (m), in the bed region (the floor to the free surface less 2 d)."""
    out = json.loads(run_cli("analyse", dump, "--region", "bed", "--wall", "z=0", "--profile", "z:2d",
                             "--profile-range", f"0,{profile_to}", "--json", "-q").stdout)["frames"][0]
    profile = [s["phi"] for s in out["profile"]["slices"]]
    c = out["contacts"]
    return [out["region"]["phi"], c["z_mean"] + c["z_wall_mean"], out["steinhardt"]["q6"]["mean"], *profile]


def pour_on_both_engines(tmp_path, scene, profile_to, *overrides):
    """Seeds 1–3 of pour `scene` through `granpack run`, on granpack's engine and on LAMMPS
    (`--engine lammps`): each engine's beds ([`bed`]), and LAMMPS' decks and logs."""
    beds, decks = {}, []
    for engine in ["granpack", "lammps"]:
        study = tmp_path / engine
        lammps = ["--lammps", LMP] if engine == "lammps" else []
        p = granpack_with_lammps("run", scene, "--engine", engine, *lammps, "--seeds", "3",
                                 "-q", "--out", study, *overrides)
        assert p.returncode == 0, p.stderr
        import csv
        with open(study / "metrics.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert [(r["engine"], r["milestone"], r["warnings"]) for r in rows] == [(engine, "settled", "")] * 3
        runs = sorted((study / "runs").iterdir(), key=lambda d: d.name)
        assert [d.name[-5:] for d in runs] == [f"seed{s}" for s in SCENE_SEEDS]
        beds[engine] = np.array([bed(d / "settled.dump", profile_to) for d in runs])
        if engine == "lammps":
            decks = [(d / "in.granpack").read_text() + (d / "log.lammps").read_text() for d in runs]
    return beds["granpack"], beds["lammps"], decks


def assert_beds_agree(label, g, l):
    """Each measure's means over the seeds within four standard errors of the difference
    (from the two engines' seed-to-seed spread)."""
    n = g.shape[0]
    se = np.sqrt((g.var(axis=0, ddof=1) + l.var(axis=0, ddof=1)) / n)
    names = ["phi", "Z with the floor", "q6", *[f"phi of slice {k}" for k in range(g.shape[1] - 3)]]
    for k, name in enumerate(names):
        diff = abs(l[:, k].mean() - g[:, k].mean())
        print(f"{label}, {name}: granpack {g[:, k].mean():.4f} ± {g[:, k].std(ddof=1):.4f}, "
              f"LAMMPS {l[:, k].mean():.4f} ± {l[:, k].std(ddof=1):.4f}, {diff / se[k]:.2f} standard errors")
        assert diff <= 4 * se[k], (name, g[:, k], l[:, k])


def test_a_pour_on_lammps_settles_into_granpacks_bed_within_the_seed_spread(tmp_path):
    """The same Hertz pour on both engines, seeds 1–3: LAMMPS' fix pour (its own positions;
    the same batches, interval, heights and insertion speeds, and batches that go in short
    once the bed reaches the region), fix wall/gran and pair granular with tangential mindlin,
    run by `granpack run --engine lammps`, against granpack's engine with its mindlin policy
    and `insertion.fallen_from_top`. The bed's φ, Z with the floor, mean q6 and its 2 d slices
    agree within four standard errors of the difference."""
    assert LMP.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    g, l, decks = pour_on_both_engines(tmp_path, "pour-box", 0.008, *SMALL_POUR)
    for text in decks:
        assert "fix pour all pour 1000" in text and "wall/gran granular hertz/material" in text
        assert "Particle insertion: 250 every 920 steps" in text
    assert_beds_agree("pour", g, l)


def test_the_lammps_pour_example_gives_one_bed_on_both_engines(tmp_path):
    """LAMMPS examples/pour as the built-in scene pour-lammps (gran/hooke/history 2000 NULL 50
    NULL 0.5 0, 3000 spheres in batches of 402 every 3162 steps at fix pour's speeds), on
    granpack's engine and as the exported deck on LAMMPS, seeds 1–3: φ, Z with the floor, q6
    and the profile's 2 d slices within four standard errors of the difference. The deck's
    floor is `wall/gran granular` (LAMMPS' classic `hooke/history` wall scales k_t by the
    contact radius), and its settling runs skip their setup, which would restart fix pour's
    clock every 2000 steps."""
    assert LMP.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    g, l, decks = pour_on_both_engines(tmp_path, "pour-lammps", 4.0)
    for text in decks:
        assert "pair_style gran/hooke/history 2000.0 571.4285714285714 50.0 0.0 0.5 0" in text
        assert ("wall/gran granular hooke 2000.0 50.0 damping mass_velocity tangential linear_history "
                "571.4285714285714 0.0 0.5 zplane 0.0 NULL") in text
        assert "Particle insertion: 402 every 3162 steps" in text
    assert_beds_agree("pour-lammps", g, l)


# Forty spheres thrown into a container, small enough to follow step by step on both engines:
# the Hertz pours with LAMMPS' tangential law (mindlin), onto a floor and into pour-cylinder's
# cylinder (thrown sideways, so that they strike its curved wall), and LAMMPS' own pour example's
# Hooke law. Each scene's steps, overrides, and whether it must reach a curved wall.
FLOOR_ONLY = ["--set", 'walls=[{kind="plane", point_m=[0.0,0.0,0.0], normal=[0.0,0.0,1.0]}]']
STEP_BY_STEP = {
    "pour-box": (700, False, [
        "--set", "box.lo_m=[-0.006,-0.006,0.0]", "--set", "box.hi_m=[0.006,0.006,0.007]",
        "--set", "insertion.region_lo_m=[-0.006,-0.006,0.0015]",
        "--set", "insertion.region_hi_m=[0.006,0.006,0.0065]",
        "--set", "contact.tangential=mindlin", *FLOOR_ONLY,
    ]),
    "pour-cylinder": (1000, True, [
        "--set", "insertion.region_lo_m=[-0.0077,-0.0077,0.002]",
        "--set", "insertion.region_hi_m=[0.0077,0.0077,0.012]",
        "--set", "insertion.velocity_m_s=[0.3,0.2,-0.3]",
        "--set", "contact.tangential=mindlin",
    ]),
    "pour-lammps": (2000, False, [
        "--set", "box.lo_m=[-3.0,-3.0,0.0]", "--set", "box.hi_m=[3.0,3.0,3.5]",
        "--set", "insertion.region_lo_m=[-3.0,-3.0,1.2]", "--set", "insertion.region_hi_m=[3.0,3.0,3.3]",
        *FLOOR_ONLY,
    ]),
}

# The deck's lines that make the physics; the rest insert and settle, which this test replaces.
PHYSICS = ("units", "atom_style", "atom_modify", "boundary", "newton", "comm_modify", "pair_style",
           "pair_coeff", "timestep", "fix integrate", "fix gravity", "fix wall_", "neighbor", "neigh_modify")


def dump_rows(path):
    """A dump's rows (id type x y z vx vy vz radius ωx ωy ωz) in id order."""
    rows = np.loadtxt(path, skiprows=9, ndmin=2)
    return rows[np.argsort(rows[:, 0])]


@pytest.mark.parametrize("scene", sorted(STEP_BY_STEP))
def test_a_pour_step_by_step_is_lammps_to_rounding(tmp_path, scene):
    """Forty spheres of a built-in pour's law, inserted in one batch and followed for 700 or
    1000 (Hertz, mindlin) or 2000 (Hooke, history) steps on both engines from the same state: the
    state after granpack's first step, before any contact, read into LAMMPS with the physics
    lines of the exported deck (pair style, walls, gravity, integrator). By then the spheres
    have landed, collided, slid and spun, on the floor and on one another. Positions,
    velocities and spins agree to 1e-6 of their largest values: the laws, their lever arms and
    the walls are LAMMPS' to rounding (chaos doubles a rounding difference every few dozen
    steps, which sets how long a run can be followed). A granpack law with r − δ/2 lever arms
    in the contact velocity, LAMMPS' classic `wall/gran hooke/history` floor, or a cylinder
    flat at each contact (R* = r), differs by 1e-4 to 1e-1."""
    assert LMP.is_file(), "lammps[mpi] missing from the test venv (scripts/test.sh installs it)"
    steps, curved, overrides = STEP_BY_STEP[scene]
    overrides = [*overrides, "--set", "particles.count=40", "--set", "insertion.batch=40"]

    def granpack(max_steps):
        out = tmp_path / f"granpack_{max_steps}"
        run_cli("generate", scene, "-q", "--out", out, *overrides, "--set", f"settle.max_steps={max_steps}",
                check=False)
        return dump_rows(out / "settled.dump"), json.loads((out / "run.json").read_text())["report"]
    start, first = granpack(1)
    assert (first["relaxed"]["contacts"], first["relaxed"]["wall_contacts"]) == (0, 0)
    end, last = granpack(1 + steps)
    # Pair contacts (summed over the steps), the floor's, contacts that slid, spins.
    assert last["counters"]["contact_evaluations"] > 1000 and last["relaxed"]["wall_contacts"] > 0
    assert last["relaxed"]["friction_work_j"] > 0 and np.abs(end[:, 9:12]).max() > 0.5

    deck_dir = tmp_path / "deck"
    run_cli("export", "lammps", scene, "-q", "--out", deck_dir, *overrides)
    deck = (deck_dir / "in.granpack").read_text().splitlines()
    physics = [line for line in deck if line.startswith(PHYSICS)]
    assert any("wall/gran granular" in line for line in physics), physics
    scene_used = json.loads((tmp_path / "granpack_1" / "settled.json").read_text())["scene"]
    lo, hi = scene_used["box"]["lo_m"], scene_used["box"]["hi_m"]
    cylinders = [w["radius_m"] for w in scene_used["walls"] if w["kind"] == "cylinder"]
    if curved:  # a sphere presses on the cylinder at the end: R* there is the curved wall's
        assert len(cylinders) == 1 and (np.hypot(end[:, 2], end[:, 3]) + end[:, 8]).max() > cylinders[0]
    density = scene_used["particles"]["density_kg_m3"]
    def words(*values):  # every digit of each double, as the dumps carry them
        return " ".join("%.17g" % v for v in values)
    data = [f"granpack state after step 1\n\n{len(start)} atoms\n1 atom types\n"]
    data += [f"{words(lo[a], hi[a])} {c}lo {c}hi\n" for a, c in enumerate("xyz")]
    data.append("\nAtoms # sphere\n\n")
    data += [f"{int(r[0])} 1 {words(2 * r[8], density, *r[2:5])}\n" for r in start]
    data.append("\nVelocities\n\n")
    data += [f"{int(r[0])} {words(*r[5:8], *r[9:12])}\n" for r in start]
    (tmp_path / "start.data").write_text("".join(data))
    at = next(k for k, line in enumerate(physics) if line.startswith("comm_modify")) + 1
    physics[at:at] = ["read_data start.data"]
    physics += ["thermo 0", f"run {steps}",
                "write_dump all custom end.dump id type x y z vx vy vz radius omegax omegay omegaz "
                "modify sort id format float %.17g"]
    (tmp_path / "in.step").write_text("\n".join(physics) + "\n")
    p = subprocess.run([str(LMP), "-in", "in.step", "-log", "none", "-screen", "none"], cwd=tmp_path,
                       env=lammps_env(), capture_output=True, text=True)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    theirs = dump_rows(tmp_path / "end.dump")
    assert (theirs[:, 0] == end[:, 0]).all()
    for name, cols in [("positions", slice(2, 5)), ("velocities", slice(5, 8)), ("spins", slice(9, 12))]:
        gap = np.abs(end[:, cols] - theirs[:, cols]).max()
        scale = np.abs(end[:, cols]).max()
        print(f"{scene}, {name}: largest difference {gap:.3e} of {scale:.3e}")
        assert gap <= 1e-6 * scale, (name, gap, scale)
