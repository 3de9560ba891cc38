"""Frames made from other packages' objects equal the frame granpack.read makes of the same
file: MDAnalysis (float32 coordinates), ASE, OVITO (headless, from PyPI) and freud."""
import numpy as np
import pytest

import granpack
from conftest import FIXTURES

FILE = FIXTURES / "dense_2000.dump"


@pytest.fixture(scope="module")
def ours():
    return next(iter(granpack.read(str(FILE))))


def by_id(frame):
    order = np.argsort(frame.ids)
    return frame.ids[order], frame.positions[order], frame.radii[order]


def assert_same_frame(f, ours, rtol, analyse=True):
    assert len(f) == len(ours)
    assert np.allclose(f.box.lengths, ours.box.lengths, rtol=rtol)
    assert f.box.periodic == ours.box.periodic
    ids, pos, rad = by_id(f)
    ids0, pos0, rad0 = by_id(ours)
    assert np.array_equal(ids, ids0)
    shift = np.asarray(ours.box.lo) - np.asarray(f.box.lo)
    L = np.asarray(ours.box.lengths)
    delta = (pos + shift - pos0 + L / 2) % L - L / 2  # equal up to a period
    assert np.max(np.abs(delta)) <= rtol * L.max()
    assert np.allclose(rad, rad0, rtol=rtol)
    if not analyse:
        return
    a, b = granpack.analyse(f).summary, granpack.analyse(ours).summary
    for key in ["peak_g", "cn_first_min", "first_min_r_over_d"]:
        assert np.isclose(a["rdf"][key], b["rdf"][key], rtol=1e-4), key
    assert abs(a["contacts"]["z_mean"] - b["contacts"]["z_mean"]) < 0.01


def test_mdanalysis(ours):
    import MDAnalysis as mda

    u = mda.Universe(str(FILE), topology_format="LAMMPSDUMP", format="LAMMPSDUMP")
    radius = ours.radii[np.argsort(ours.ids)][np.argsort(np.argsort(u.atoms.ids))]
    # MDAnalysis keeps no boundary flags: every axis periodic, and said so.
    with pytest.warns(granpack.GranpackWarning, match="no boundary flags"):
        f = granpack.Frame.from_mdanalysis(u, radius=radius)
    assert f.box.periodic == (True, True, True)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", granpack.GranpackWarning)
        walled = granpack.Frame.from_mdanalysis(u, radius=radius, periodic=(True, True, False))
    assert walled.box.periodic == (True, True, False)
    import inspect

    assert "periodic=None" in str(inspect.signature(granpack.Frame.from_mdanalysis))
    assert "periodic" in granpack.Frame.from_mdanalysis.__doc__
    # MDAnalysis stores float32: touching pairs move between the bins at d, so the analysis
    # is not compared, only the frame.
    assert_same_frame(f, ours, rtol=1e-6, analyse=False)


def test_ase(ours):
    import ase.io

    atoms = ase.io.read(str(FILE), format="lammps-dump-text")  # sorted by id, ids dropped
    ids = np.sort(ours.ids)
    atoms.arrays["id"] = ids
    radius = dict(zip(ours.ids.tolist(), ours.radii.tolist()))
    f = granpack.Frame.from_ase(atoms, radius=np.array([radius[i] for i in ids.tolist()]))
    assert_same_frame(f, ours, rtol=1e-12)


def test_ovito(ours):
    from ovito.io import import_file

    data = import_file(str(FILE)).compute()
    f = granpack.Frame.from_ovito(data)
    assert_same_frame(f, ours, rtol=1e-12)


def test_freud(ours):
    import freud

    L = np.asarray(ours.box.lengths)
    box = freud.box.Box.from_box(L)
    f = granpack.Frame.from_freud(box, ours.positions - np.asarray(ours.box.lo) - L / 2, ours.radii, ids=ours.ids)
    assert_same_frame(f, ours, rtol=1e-6, analyse=False)  # freud keeps its box in float32
