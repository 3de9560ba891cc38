"""granpack.generate grows the packing `granpack generate` grows (same scene and seed, same
bits), and granpack.cli/run drive the command line in this process."""
import json
from pathlib import Path

import numpy as np
import pytest

import granpack
from conftest import run_cli

SCENE = ["particles.count=120", "growth.grow_steps=3000", "growth.grow_every=20",
         "growth.alpha_target=0.35", "output.milestones=[0.2, 0.35]"]


def test_generate_equals_the_cli(tmp_path):
    out = tmp_path / "cli"
    run_cli("generate", "-q", "--seed", "3", "--out", out, *sum((["--set", s] for s in SCENE), []))
    ours = granpack.generate(seed=3, set=SCENE, out=tmp_path / "py")
    assert [m["milestone"] for m in ours] == [0.2, 0.35]
    for m in ours:
        stem = f"phi_{m['milestone']}"
        ref = next(iter(granpack.read(str(out / f"{stem}.dump"))))
        mine = next(iter(granpack.read(str(tmp_path / "py" / f"{stem}.dump"))))
        assert (out / f"{stem}.dump").read_bytes() == (tmp_path / "py" / f"{stem}.dump").read_bytes()
        order = np.argsort(ref.ids)
        f = m["frame"]
        assert np.array_equal(f.ids, np.sort(ref.ids))
        assert np.allclose(f.positions, ref.positions[order], rtol=0, atol=1e-12 * f.box.lengths.max())
        assert np.isclose(m["phi"], f.phi_nominal, rtol=1e-12)
        info = json.loads((out / f"{stem}.json").read_text())
        assert m["step"] == info["step"] and info["milestone"] == m["milestone"]
        assert len(mine) == len(ref)


def test_cli_in_process_returns_exit_codes(tmp_path, capfd):
    assert granpack.cli(["metrics"]) == 0
    assert "peak_g" in capfd.readouterr().out
    assert granpack.cli(["analyse", str(tmp_path / "missing.dump")]) == 1
    assert granpack.cli(["no-such-command"]) == 2


def test_run_sweeps_in_process(tmp_path):
    out = tmp_path / "run"
    done = granpack.run(model=["hertz"], restitution=[0.5], seeds=1, grow_every=[20], out=str(out),
                        set=SCENE, quiet=True, rmax="2.5d")
    header = (out / "metrics.csv").read_text().splitlines()[0].split(",")
    assert "peak_g" in header and len((out / "metrics.csv").read_text().splitlines()) == 3
    assert done["runs"] == 1 and done["skipped"] == 0 and done["rows"] == 2
    assert Path(done["report"]).is_file() and all(Path(c).is_file() for c in done["charts"])
    # The analysis keywords reached the library: the table's r_max is the one asked for.
    rows = (out / "metrics.csv").read_text().splitlines()
    assert rows[1].split(",")[header.index("rdf_r_max_over_d")] == "2.5"
    # Again: the run is reused, as on the command line.
    again = granpack.run(model=["hertz"], restitution=[0.5], seeds=1, grow_every=[20], out=str(out),
                         set=SCENE, quiet=True, rmax="2.5d")
    assert again["skipped"] == 1


def test_run_and_tradeoff_refuse_bad_settings_before_any_step(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ValueError, match="rdf_run=nope: no run of this sweep"):
        granpack.run(model=["hertz"], restitution=[0.5], seeds=1, out=str(out), set=SCENE, rdf_run="nope")
    with pytest.raises(ValueError, match="keep 6 in l="):
        granpack.run(seeds=1, out=str(out), set=SCENE, l=[4])
    with pytest.raises(ValueError, match="centres_sizes=: each size must be at least 1000"):
        granpack.tradeoff(seeds=1, out=str(tmp_path / "t"), set=SCENE, centres_sizes=[10])
    assert not out.exists() and not (tmp_path / "t").exists()


def test_generate_polydisperse_and_frictional_scenes(tmp_path):
    """The new scene keys through the Python package: per-sphere radii in the frames (a 1:3
    bidisperse draw, exact φ), spins in the frictional dump."""
    bidisperse = SCENE + ['particles.radius_distribution={kind="discrete", radii_m=[1e-6, 3e-6], fractions=[0.5, 0.5]}']
    frames = granpack.generate(seed=2, set=bidisperse)
    for m in frames:
        f = m["frame"]
        r = np.asarray(f.radii)
        assert np.isclose(r.max() / r.min(), 3.0, rtol=1e-12)
        assert abs((r == r.min()).sum() - 60) == 0
        assert np.isclose((4 / 3 * np.pi * r**3).sum() / np.prod(f.box.lengths), m["phi"], rtol=1e-12)
    frictional = SCENE + ["contact.tangential=history", "contact.friction_coefficient=0.5"]
    granpack.generate(seed=2, set=frictional, out=tmp_path / "mu")
    header = (tmp_path / "mu" / "phi_0.35.dump").read_text().splitlines()[8]
    assert header.endswith("radius omegax omegay omegaz")
    run = json.loads((tmp_path / "mu" / "run.json").read_text())
    assert run["report"]["kernel"] == "hertz/damped/none/history/monodisperse"


POUR = ["particles.count=300", "insertion.batch=150"]


def test_a_builtin_pour_by_name_gives_its_settled_bed_as_the_cli_does(tmp_path):
    out = tmp_path / "cli"
    run_cli("generate", "pour-cylinder", "-q", "--out", out, *sum((["--set", s] for s in POUR), []))
    ours = granpack.generate("pour-cylinder", set=POUR, out=tmp_path / "py")
    assert [m["milestone"] for m in ours] == ["settled"]
    assert (out / "settled.dump").read_bytes() == (tmp_path / "py" / "settled.dump").read_bytes()
    bed = ours[0]["frame"]
    assert len(bed) == 300 and not any(bed.box.periodic)
    # The bed lies on the floor, inside the tube.
    assert bed.positions[:, 2].min() > 0.0 and np.hypot(*bed.positions[:, :2].T).max() < 0.012
    region = json.loads((out / "settled.json").read_text())["bed_region"]
    assert region == "cylinder:z,0,0,0.012,0,0.06&bed:z"
    with pytest.raises(ValueError, match="no built-in scene of that name"):
        granpack.generate("pour-bucket")
