"""granpack.analyse on frames from granpack.read equals `granpack analyse` bit for bit: the
summary record, every g(r) column and every per-particle column, on every fixture."""
import numpy as np
import pytest

import granpack
from conftest import DUMPS, FIXTURES, cli_outputs, number, read_csv, same

SETTINGS = [
    ({}, []),
    (dict(neighbours="knn:12", l=(4, 6, 8), w=True, rmax="2d", bins=150),
     ["--neighbours", "knn:12", "--l", "4,6,8", "--w", "--rmax", "2d", "--bins", "150"]),
    (dict(centres=0.25, centres_seed=7), ["--centres", "0.25", "--centres-seed", "7"]),
    (dict(fast=0.2, centres_seed=3), ["--fast", "0.2", "--centres-seed", "3"]),
    (dict(sweep_precision="f32"), ["--sweep-precision", "f32"]),
    (dict(fabric=True), ["--fabric"]),
]


def check_frame(analysis, record, rdf_rows, particle_rows):
    # A warning names its settings in each front end's spelling (--region, region=): the same
    # warnings, otherwise the same record.
    api, cli = dict(analysis.summary), dict(record)
    assert len(api.pop("warnings", [])) == len(cli.pop("warnings", []))
    assert api == cli
    rdf = analysis.rdf
    for col in ["r_lo", "r_hi", "r_mid", "r_over_d", "pairs_ordered", "ideal_pairs", "g", "n_r"]:
        assert same(rdf[col], [number(r[col]) for r in rdf_rows]), col
    p = analysis.particles
    assert [int(r["id"]) for r in particle_rows] == p["id"].tolist()
    for col in particle_rows[0]:
        if col in ("frame", "id", "type"):
            continue
        assert same(p[col], [number(r[col]) for r in particle_rows]), col
    if p["type"] is not None:
        assert [int(r["type"]) for r in particle_rows] == p["type"].tolist()


@pytest.mark.parametrize("dump", DUMPS)
@pytest.mark.parametrize("settings,flags", SETTINGS, ids=["defaults", "knn-w-bins", "centres", "fast", "f32", "fabric"])
def test_api_equals_cli(tmp_path, dump, settings, flags):
    path = FIXTURES / dump
    out, summary = cli_outputs(tmp_path, [path], *flags)
    rdf_rows = read_csv(out / "rdf.csv")
    particle_rows = read_csv(out / "particles.csv")
    frames = list(granpack.read(str(path)))
    assert len(frames) == len(summary["frames"])
    for frame, record in zip(frames, summary["frames"]):
        a = granpack.analyse(frame, **settings)
        k = str(record["frame"])
        check_frame(
            a,
            record,
            [r for r in rdf_rows if r["frame"] == k],
            [r for r in particle_rows if r["frame"] == k],
        )


def test_rdf_object_accumulates_as_the_cli_sums_frames(tmp_path):
    path = FIXTURES / "three_frames.dump"
    out, summary = cli_outputs(tmp_path, [path])
    rdf = granpack.Rdf()
    for k, frame in enumerate(granpack.read(str(path))):
        rdf.compute(frame, reset=(k == 0))
    assert rdf.frames == 3
    assert rdf.summary == summary["combined_rdf"]
    rows = [r for r in read_csv(out / "rdf.csv") if r["frame"] == "all"]
    assert same(rdf.g, [number(r["g"]) for r in rows])
    # reset=True starts again
    one = granpack.Rdf().compute(next(iter(granpack.read(str(path)))))
    assert one.summary == summary["frames"][0]["rdf"]


def test_rdf_object_with_subsampled_centres_follows_the_cli(tmp_path):
    # granpack.Rdf(centres=) takes the same centres as --centres (same seed, same file), with
    # the same standard errors, and summed over frames as the command line sums them.
    path = FIXTURES / "three_frames.dump"
    out, summary = cli_outputs(tmp_path, [path], "--centres", "0.3", "--centres-seed", "4")
    rdf = granpack.Rdf(centres=0.3, centres_seed=4)
    for k, frame in enumerate(granpack.read(str(path))):
        one = granpack.Rdf(centres=0.3, centres_seed=4).compute(frame)
        assert one.summary == summary["frames"][k]["rdf"]
        assert "peak_g_se" in one.summary
        rdf.compute(frame, reset=(k == 0))
    assert rdf.summary == summary["combined_rdf"]


def test_contacts_and_steinhardt_objects_match_the_analysis():
    frame = next(iter(granpack.read(str(FIXTURES / "dense_2000.dump"))))
    a = granpack.analyse(frame)
    c = granpack.Contacts(1e-6).compute(frame)
    assert c.z_mean == a.summary["contacts"]["z_mean"]
    assert c.contacts.tolist() == a.particles["contacts"].tolist()
    s = granpack.Steinhardt(l=(4, 6), neighbours="cutoff:1.2d").compute(frame)
    assert same(s.particle_order, np.column_stack([a.particles["q4"], a.particles["q6"]]))
    s = granpack.Steinhardt(l=[6], average=True).compute(frame)
    assert same(s.particle_order, a.particles["avg_q6"])
    assert s.order == [a.summary["steinhardt"]["q6"]["global"]]


def test_frames_selection_and_several_files_follow_the_cli(tmp_path):
    files = [FIXTURES / "three_frames.dump", FIXTURES / "fcc_4.dump"]
    out, summary = cli_outputs(tmp_path, files, "--frames", "-3:")
    frames = list(granpack.read([str(f) for f in files], frames="-3:"))
    assert [f.index for f in frames] == [r["frame"] for r in summary["frames"]] == [1, 2, 3]
    for f, r in zip(frames, summary["frames"]):
        assert granpack.analyse(f).summary == r


def test_metrics_columns_are_the_cli_header(tmp_path):
    out, _ = cli_outputs(tmp_path, [FIXTURES / "fcc_4.dump"], "--l", "4,6,8")
    header = (out / "metrics.csv").read_text().splitlines()[0].split(",")
    assert granpack._granpack.metrics_columns([4, 6, 8]) == header
    names = {m["column"] for m in granpack.metrics() if m["column"]}
    assert "peak_g" in names and "q{l}_mean" in names
    assert all(m["unit"] and m["definition"] for m in granpack.metrics())


def test_settings_are_checked_with_the_argument_named():
    frame = next(iter(granpack.read(str(FIXTURES / "fcc_4.dump"))))
    with pytest.raises(ValueError, match="^l:"):
        granpack.analyse(frame, l=[40])
    with pytest.raises(ValueError, match="contact_tolerance"):
        granpack.analyse(frame, contact_tolerance=2.0)
    with pytest.raises(ValueError, match="neighbours"):
        granpack.analyse(frame, neighbours="nearest")
    with pytest.raises(ValueError, match="rmax"):
        granpack.analyse(frame, rmax="-1d")


def test_to_pandas_has_the_particle_columns():
    frame = next(iter(granpack.read(str(FIXTURES / "fcc_4.dump"))))
    df = granpack.analyse(frame).to_pandas()
    assert list(df.columns)[:5] == ["id", "type", "radius", "contacts", "neighbours"]
    assert len(df) == len(frame)


def test_results_do_not_depend_on_threads():
    frame = next(iter(granpack.read(str(FIXTURES / "dense_2000.dump"))))
    one = granpack.analyse(frame, threads=1)
    two = granpack.analyse(frame, threads=2)
    assert one.summary == two.summary
    for k in one.particles:
        if one.particles[k] is not None:
            assert same(one.particles[k], two.particles[k]), k
    with pytest.raises(ValueError, match="threads"):
        granpack.analyse(frame, threads=0)


def test_f32_sweeps_follow_the_cli_and_f32_exact_gives_the_f64_histogram(tmp_path):
    # granpack.Rdf(sweep_precision=) counts as --sweep-precision does, with its rounding tally
    # summed over frames; f32-exact's histogram is the f64 one.
    path = FIXTURES / "three_frames.dump"
    frames = list(granpack.read(str(path)))
    exact = granpack.Rdf()
    for k, frame in enumerate(frames):
        exact.compute(frame, reset=(k == 0))
    for precision in ("f32", "f32-exact"):
        out, summary = cli_outputs(tmp_path / precision, [path], "--sweep-precision", precision)
        rdf = granpack.Rdf(sweep_precision=precision)
        for k, frame in enumerate(frames):
            rdf.compute(frame, reset=(k == 0))
        assert rdf.summary == summary["combined_rdf"]
        assert rdf.summary["sweep_precision"] == precision
        edge = rdf.summary["f32_edge_pairs"]
        assert edge == sum(f["rdf"]["f32_edge_pairs"] for f in summary["frames"])
        if precision == "f32-exact":
            assert same(rdf.g, exact.g)
            assert 0 <= rdf.summary["f32_changed_pairs"] <= edge
        else:
            assert rdf.summary["f32_changed_pairs"] is None
            # Only edge pairs can move: pair counts differ from f64 by at most twice their number.
            pairs = rdf.arrays["pairs_ordered"].astype(np.int64)
            want = exact.arrays["pairs_ordered"].astype(np.int64)
            assert np.abs(pairs - want).sum() <= 2 * edge
    with pytest.raises(ValueError, match="f32-exact"):
        granpack.Rdf(sweep_precision="f16")
