"""The analysis entry points take one set of keyword arguments, parsed in one place."""
import inspect

import pytest

import granpack
from granpack import _granpack

from conftest import FIXTURES


def test_analyse_shows_every_analysis_keyword_and_threads():
    shown = inspect.signature(granpack.analyse).parameters
    assert list(shown)[0] == "frame"
    assert set(_granpack.analysis_keywords()) | {"threads"} == set(shown) - {"frame"}


def test_the_stub_lists_the_same_keywords():
    # The .pyi is what editors show: it must not drift from what the function takes.
    import ast
    import pathlib

    tree = ast.parse((pathlib.Path(granpack.__file__).parent / "_granpack.pyi").read_text())
    stub = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "analyse")
    names = {a.arg for a in stub.args.kwonlyargs}
    assert names == set(_granpack.analysis_keywords()) | {"threads"}


@pytest.mark.parametrize("call", ["analyse", "analyse_many"])
def test_an_unknown_keyword_is_refused_by_both_entry_points(call):
    frame = next(iter(granpack.read(str(FIXTURES / "sc_4.dump"))))
    with pytest.raises(TypeError, match="unexpected keyword argument 'rmaxx'"):
        if call == "analyse":
            granpack.analyse(frame, rmaxx="3d")
        else:
            granpack.analyse_many(str(FIXTURES / "sc_4.dump"), rmaxx="3d")


def test_both_entry_points_take_the_xi_options():
    # analyse_many once lacked rdf_variable, xi_max, dxi and size_classes.
    a = granpack.analyse(next(iter(granpack.read(str(FIXTURES / "three_frames.dump")))), rdf_variable="xi")
    many = granpack.analyse_many(str(FIXTURES / "three_frames.dump"), frames="0", rdf_variable="xi")
    assert many.frames[0]["xi"] == a.summary["xi"]


def test_a_refusal_names_the_setting_as_a_keyword_argument():
    # The library marks the setting; Python spells it as its keyword, the command line as a flag.
    frame = next(iter(granpack.read(str(FIXTURES / "fcc_4.dump"))))
    with pytest.raises(granpack.AnalysisError, match="neighbours=knn:400 asks for 400 neighbours") as e:
        granpack.analyse(frame, neighbours="knn:400")
    assert "‹" not in str(e.value) and "--neighbours" not in str(e.value)
    with pytest.raises(ValueError, match=r"^fast: the relative error must be in \(0, 1\)"):
        granpack.analyse(frame, fast=2.0)


def test_walls_edge_and_outside_match_the_command_line(tmp_path):
    import json
    from conftest import run_cli

    path = FIXTURES / "walled_1500.dump"
    frame = next(iter(granpack.read(str(path), outside="refuse")))
    a = granpack.analyse(frame, walls=["z=lo", "z=hi"], rattlers=4, edge="guard")
    cli = json.loads(run_cli("analyse", path, "--json", "--wall", "z=lo", "--wall", "z=hi",
                             "--rattlers", "--edge", "guard").stdout)["frames"][0]
    assert a.summary["contacts"] == cli["contacts"] and a.summary["contacts"]["wall_contacts"] > 0
    assert a.summary["rdf"] == cli["rdf"] and "r_max inside" in a.summary["rdf"]["region"]
    with pytest.raises(ValueError, match="unknown outside policy `keep`"):
        granpack.read(str(path), outside="keep")


def test_a_profile_matches_the_command_line():
    import json
    from conftest import run_cli

    path = FIXTURES / "fcc_4.dump"
    a = granpack.analyse(next(iter(granpack.read(str(path)))), profile="z:0.3d", profile_range="0,3d")
    cli = json.loads(run_cli("analyse", path, "--json", "--profile", "z:0.3d",
                             "--profile-range", "0,3d").stdout)["frames"][0]
    assert a.summary["profile"] == cli["profile"] and len(a.summary["profile"]["slices"]) == 10
