"""analyse_many on a Dask LocalCluster with two workers equals the serial CLI bit for bit:
per-frame records in frame order, g(r) summed over every frame (the `all` rows)."""
import pytest

import granpack
from conftest import FIXTURES, cli_outputs, number, read_csv, same

FILES = [FIXTURES / "three_frames.dump", FIXTURES / "dense_2000.dump", FIXTURES / "three_frames.dump"]


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def check(result, out, summary):
    assert result.frames == summary["frames"]
    assert result.combined_rdf == summary["combined_rdf"]
    rows = [r for r in read_csv(out / "rdf.csv") if r["frame"] == "all"]
    for col in ["pairs_ordered", "ideal_pairs", "g", "n_r", "r_mid"]:
        assert same(result.rdf[col], [number(r[col]) for r in rows]), col


def test_two_workers_equal_the_cli(tmp_path, client):
    out, summary = cli_outputs(tmp_path, FILES)
    result = granpack.analyse_many([str(f) for f in FILES], client=client)
    assert len(result.frames) == 7
    check(result, out, summary)
    assert len(client.scheduler_info()["workers"]) == 2


def test_selection_and_settings_on_the_cluster(tmp_path, client):
    out, summary = cli_outputs(tmp_path, FILES, "--frames", "1::2", "--neighbours", "knn:12", "--l", "6")
    result = granpack.analyse_many([str(f) for f in FILES], frames="1::2", client=client,
                                   neighbours="knn:12", l=[6], chunk=2)
    check(result, out, summary)


def test_locally_without_a_client(tmp_path):
    out, summary = cli_outputs(tmp_path, FILES[:1])
    check(granpack.analyse_many(str(FILES[0])), out, summary)


def test_subsampled_centres_on_the_cluster_keep_their_errors(tmp_path, client):
    # The g(r) of a random share of centres crosses the workers with its error groups, so the
    # summed record carries the same standard errors as the command line's.
    out, summary = cli_outputs(tmp_path, FILES, "--centres", "0.3", "--centres-seed", "4")
    assert "peak_g_se" in summary["combined_rdf"]
    result = granpack.analyse_many([str(f) for f in FILES], client=client, centres=0.3, centres_seed=4)
    check(result, out, summary)
    out, summary = cli_outputs(tmp_path / "fast", FILES[:1], "--fast", "0.2")
    check(granpack.analyse_many(str(FILES[0]), fast=0.2), out, summary)
