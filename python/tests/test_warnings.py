"""Every warning the command line prints reaches Python as a `granpack.GranpackWarning` (a
`UserWarning`), not only the `warnings` entry of a summary."""
import warnings

import numpy as np
import pytest

import granpack
from conftest import FIXTURES, as_flags, run_cli


def mostly_empty_bed():
    # 2000 spheres in the lower fifth of a periodic box: its octants differ in density, and
    # g(r) normalised by the box does not tend to 1.
    rng = np.random.default_rng(4)
    pos = rng.random((2000, 3)) * [20.0, 20.0, 4.0]
    return granpack.Frame(pos, 0.3, granpack.Box([0, 0, 0], [20, 20, 20]))


def write_dump(path, f):
    with open(path, "w") as out:
        out.write("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2000\nITEM: BOX BOUNDS pp pp pp\n")
        out.write("0 20\n0 20\n0 20\nITEM: ATOMS id x y z radius\n")
        for i, p in enumerate(f.positions):
            out.write(f"{i + 1} {float(p[0])!r} {float(p[1])!r} {float(p[2])!r} 0.3\n")


def test_analyse_issues_the_warnings_the_cli_prints(tmp_path):
    f = mostly_empty_bed()
    with pytest.warns(granpack.GranpackWarning) as caught:
        a = granpack.analyse(f)
    messages = [str(w.message) for w in caught]
    assert messages == a.summary["warnings"] and len(messages) >= 2, messages
    assert any("not evenly filled" in m for m in messages), messages
    assert issubclass(granpack.GranpackWarning, UserWarning)
    # The same words on the command line's stderr.
    path = tmp_path / "bed.dump"
    write_dump(path, f)
    err = run_cli("analyse", path, "-q").stderr
    for m in messages:
        assert as_flags(m) in err, (m, err)
    # A clean frame warns nothing.
    dense = next(iter(granpack.read(str(FIXTURES / "dense_2000.dump"))))
    with warnings.catch_warnings():
        warnings.simplefilter("error", granpack.GranpackWarning)
        granpack.analyse(dense)


def test_steinhardt_and_analyse_many_warn_too(tmp_path):
    f = mostly_empty_bed()
    with pytest.warns(granpack.GranpackWarning, match="not evenly filled"):
        granpack.Steinhardt().compute(f)
    path = tmp_path / "bed.dump"
    write_dump(path, f)
    with pytest.warns(granpack.GranpackWarning, match="not evenly filled"):
        granpack.analyse_many([str(path)])


def test_generate_issues_the_simulator_warnings():
    # φ 1.2: beyond Hertz's small-strain range whatever the volume fraction.
    with pytest.warns(granpack.GranpackWarning, match="small strain"):
        granpack.generate(
            set=[
                "growth.alpha_target=1.2",
                "particles.count=300",
                "growth.grow_steps=20000",
                "growth.grow_every=20",
                "output.milestones=[1.2]",
            ]
        )


def test_one_radius_of_any_numeric_type():
    # np.float32 was refused where np.float64 was taken.
    pos = np.random.default_rng(0).random((100, 3)) * 10
    box = granpack.Box([0, 0, 0], [10, 10, 10])
    for r in [0.5, np.float64(0.5), np.float32(0.5), np.array(0.5, dtype=np.float32)]:
        f = granpack.Frame(pos, r, box)
        assert np.all(f.radii == 0.5), type(r)
    assert np.all(granpack.Frame(pos, np.int64(1), box).radii == 1.0)
    with pytest.raises(ValueError, match="radii"):
        granpack.Frame(pos, "half", box)
