"""granpack against freud 3.4 on the same NumPy arrays (an independent implementation).

freud works in float32. g(r): a pair distance within float32 rounding of a bin edge can land
in the neighbouring bin, so cumulative pair counts may differ by a few ordered pairs, and every
bin whose count agrees must agree in g to float32 precision (2e-5 relative). q_l: 99.9 % of
particles agree to 1e-5 and all to 2e-5 (freud's float32 sums over ~12 bonds). freud's default ('exact') normalisation divides by N²/V where granpack divides by
N(N-1)/V (pairs of distinct particles): g_granpack = g_freud · N/(N-1)."""
import numpy as np
import pytest

import freud
import granpack
from conftest import FIXTURES


def freud_system(frame):
    b = frame.box
    L = np.asarray(b.lengths)
    box = freud.box.Box.from_box(L)
    points = frame.positions - np.asarray(b.lo) - L / 2  # freud boxes are centred on 0
    return box, points


@pytest.fixture(scope="module")
def frame():
    return next(iter(granpack.read(str(FIXTURES / "dense_2000.dump"))))


def test_rdf_bin_by_bin(frame):
    d = frame.mean_diameter
    bins, r_max = 247, 2.5 * d
    ours = granpack.Rdf(rmax=r_max, bins=bins).compute(frame)
    box, points = freud_system(frame)
    ref = freud.density.RDF(bins=bins, r_max=r_max).compute((box, points))
    n = len(frame)
    g_ref = np.asarray(ref.rdf, dtype=np.float64) * n / (n - 1)
    assert np.allclose(ours.r_mid, ref.bin_centers, rtol=1e-6)
    counts = ours.arrays["pairs_ordered"].astype(np.int64)
    ref_counts = np.rint(g_ref * ours.arrays["ideal_pairs"]).astype(np.int64)
    assert np.max(np.abs(np.cumsum(counts) - np.cumsum(ref_counts))) <= 4
    agree = counts == ref_counts
    assert agree.sum() >= bins - 4
    assert np.allclose(ours.g[agree], g_ref[agree], rtol=2e-5, atol=1e-6)
    assert ours.summary["peak_g"] > 2  # a dense packing: a real test, not zeros against zeros


@pytest.mark.parametrize("average", [False, True])
def test_steinhardt_per_particle(frame, average):
    d = frame.mean_diameter
    ours = granpack.Steinhardt(l=[4, 6], neighbours="cutoff:1.2d", average=average).compute(frame)
    box, points = freud_system(frame)
    ref = freud.order.Steinhardt(l=[4, 6], average=average)
    ref.compute((box, points), neighbors={"r_max": 1.2 * d, "exclude_ii": True})
    q_ref = np.asarray(ref.particle_order, dtype=np.float64)
    q = ours.particle_order
    assert q.shape == q_ref.shape == (len(frame), 2)
    defined = ~np.isnan(q[:, 0])
    assert defined.sum() > 0.99 * len(frame)
    diff = np.abs(q[defined] - q_ref[defined])
    assert np.percentile(diff, 99.9) < 1e-5 and diff.max() < 2e-5, diff.max()
