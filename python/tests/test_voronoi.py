"""granpack's radical Voronoi cells against independent computations.

- Equal radii: the radical tessellation is the ordinary one, so the volumes must equal
  freud 3.4's `locality.Voronoi` (voro++, float32 positions) on the same packing, to float32
  precision.
- Unequal radii, walled box: each cell is the intersection of the half-spaces
  x·n_ij ≤ (d² + r_i² − r_j²)/(2d) over every other sphere j and the box faces; scipy's
  `HalfspaceIntersection` + `ConvexHull` compute it by another route (Qhull), volume and
  number of faces per particle.
- Face-area-weighted bond order (`voronoi:weighted`, Mickel et al. 2013) equals freud's
  `order.Steinhardt(weighted=True)` over its Voronoi neighbour list (face areas as weights).
- The keywords `region`, `voronoi`, `rattlers` of `granpack.analyse` give what the CLI gives.
"""
import numpy as np
import pytest
from scipy.spatial import ConvexHull, HalfspaceIntersection

import freud
import granpack
from conftest import FIXTURES, run_cli


@pytest.fixture(scope="module")
def frame():
    return next(iter(granpack.read(str(FIXTURES / "dense_2000.dump"))))


def test_equal_radii_volumes_equal_freud(frame):
    ours = granpack.analyse(frame, voronoi=True).particles["voronoi_volume"]
    b = frame.box
    L = np.asarray(b.lengths)
    box = freud.box.Box.from_box(L)
    points = frame.positions - np.asarray(b.lo) - L / 2
    ref = freud.locality.Voronoi().compute((box, points)).volumes
    rel = np.abs(ours - ref) / ref
    # Measured here: 4.5e-7 at most, 5e-8 median (freud's float32 positions).
    assert rel.max() < 1e-5, rel.max()
    assert np.median(rel) < 1e-6
    assert abs(ours.sum() - b.volume) < 1e-10 * b.volume


def test_area_weighted_steinhardt_equals_freud(frame):
    ours = granpack.Steinhardt(l=[4, 6], neighbours="voronoi:weighted").compute(frame)
    plain = granpack.Steinhardt(l=[4, 6], neighbours="voronoi").compute(frame)
    b = frame.box
    L = np.asarray(b.lengths)
    box = freud.box.Box.from_box(L)
    points = frame.positions - np.asarray(b.lo) - L / 2
    vor = freud.locality.Voronoi().compute((box, points))
    ref = freud.order.Steinhardt(l=[4, 6], weighted=True)
    ref.compute((box, points), neighbors=vor.nlist)
    q, q_ref = ours.particle_order, np.asarray(ref.particle_order, dtype=np.float64)
    assert q.shape == q_ref.shape == (len(frame), 2)
    diff = np.abs(q - q_ref)
    # float32 positions and areas in freud.
    # Measured here: 9.9e-6 at most, 2.1e-7 median.
    assert diff.max() < 5e-5 and np.median(diff) < 2e-6, diff.max()
    # The weights matter: unweighted Voronoi neighbours give other values.
    assert np.median(np.abs(plain.particle_order - q)) > 1e-3


def non_overlapping_polydisperse(n, edge, seed):
    """Random sequential addition of spheres with radii 0.2..0.6 in a walled cube."""
    rng = np.random.default_rng(seed)
    pos, rad = [], []
    while len(pos) < n:
        r = rng.uniform(0.2, 0.6)
        x = rng.uniform(0, edge, 3)
        if all(np.linalg.norm(x - p) >= r + q for p, q in zip(pos, rad)):
            pos.append(x)
            rad.append(r)
    return np.array(pos), np.array(rad)


def halfspace_cell(i, pos, rad, lo, hi):
    """The radical cell of sphere i by Qhull: (volume, faces)."""
    x, ri = pos[i], rad[i]
    rows = []
    for j in range(len(pos)):
        if j == i:
            continue
        v = pos[j] - x
        d = np.linalg.norm(v)
        n = v / d
        h = (d * d + ri * ri - rad[j] ** 2) / (2 * d)
        rows.append([*n, -h])  # n·y - h <= 0, y relative to x
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        rows.append([*e, -(hi[a] - x[a])])
        rows.append([*(-e), -(x[a] - lo[a])])
    hs = HalfspaceIntersection(np.array(rows), np.zeros(3))
    hull = ConvexHull(hs.intersections)
    # Faces: the half-spaces with a facet of non-negligible area.
    normals = np.array(rows)[:, :3]
    active = set()
    for simplex, eq in zip(hull.simplices, hull.equations):
        area = 0.5 * np.linalg.norm(np.cross(*(hull.points[simplex[1:]] - hull.points[simplex[0]])))
        if area > 1e-12:
            active.add(int(np.argmax(normals @ eq[:3])))
    return hull.volume, len(active)


def test_polydisperse_cells_equal_halfspace_intersections():
    edge = 6.0
    pos, rad = non_overlapping_polydisperse(70, edge, seed=5)
    box = granpack.Box([0, 0, 0], [edge] * 3, periodic=[False] * 3)
    f = granpack.Frame(pos, rad, box)
    p = granpack.analyse(f, voronoi=True, rmax="0.5d", bins=10).particles
    lo, hi = np.zeros(3), np.full(3, edge)
    for i in range(len(pos)):
        v, faces = halfspace_cell(i, pos, rad, lo, hi)
        assert p["voronoi_volume"][i] == pytest.approx(v, rel=1e-9), i
        assert p["voronoi_faces"][i] == faces, i
    assert p["voronoi_volume"].sum() == pytest.approx(edge**3, rel=1e-12)


def test_keywords_give_what_the_cli_gives(tmp_path, frame):
    path = FIXTURES / "walled_1500.dump"
    f = next(iter(granpack.read(str(path))))
    a = granpack.analyse(f, region="inset:1d", voronoi=True, rattlers=4)
    run_cli("analyse", path, "--region", "inset:1d", "--voronoi", "--rattlers", "--out", tmp_path, "-q")
    import json

    cli = json.loads((tmp_path / "summary.json").read_text())["frames"][0]
    for group in ["region", "voronoi", "contacts"]:
        assert a.summary[group] == cli[group], group
    assert set(a.particles) >= {"in_region", "rattler", "local_phi", "wall_cell"}
    with pytest.raises(ValueError, match="region"):
        granpack.analyse(f, region="sphere:1")
    # The lone analyses take the region too, with the same numbers.
    rdf = granpack.Rdf(region="inset:1d").compute(f)
    assert rdf.summary == a.summary["rdf"]
    con = granpack.Contacts(region="inset:1d").compute(f)
    assert con.z_mean == a.summary["contacts"]["z_mean"]
    assert con.z_mean != granpack.Contacts().compute(f).z_mean
    with pytest.raises(ValueError, match="region"):
        granpack.Contacts(region="sphere:1")


def test_xi_keywords_give_what_the_cli_gives(tmp_path):
    import json

    path = FIXTURES / "dense_2000.dump"
    f = next(iter(granpack.read(str(path))))
    a = granpack.analyse(f, rdf_variable="xi", size_classes="auto", dxi=0.02)
    run_cli("analyse", path, "--rdf-variable", "xi", "--size-classes", "auto", "--dxi", "0.02", "--out", tmp_path, "-q")
    cli = json.loads((tmp_path / "summary.json").read_text())["frames"][0]
    assert a.summary["xi"] == cli["xi"]
    assert abs(a.summary["xi"]["peak_xi"] - 1.0) < 0.02
    with pytest.raises(ValueError, match="rdf_variable"):
        granpack.analyse(f, rdf_variable="q")


def test_a_region_larger_than_a_periodic_box_counts_the_box_once():
    # Simple cubic lattice in a periodic box 10 wide; a cylinder of radius 50 around it holds
    # every point of the box once (its volume is the box's, not the disc's 7.85e4).
    g = (np.arange(10) + 0.5).astype(np.float64)
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    f = granpack.Frame(pos, 0.5, granpack.Box([0, 0, 0], [10, 10, 10]))
    whole = granpack.analyse(f)
    a = granpack.analyse(f, region="cylinder:z,5,5,50,0,10")
    assert a.summary["region"]["volume"] == pytest.approx(1000.0, rel=1e-12)
    assert a.summary["region"]["phi"] == pytest.approx(np.pi / 6, rel=1e-12)
    np.testing.assert_allclose(a.rdf["g"], whole.rdf["g"], rtol=1e-12)
    # A box that crosses a face comes back through the opposite one.
    c = granpack.analyse(f, region="box:8,12,0,10,0,10", rmax="1.5d")
    assert c.summary["region"]["particles"] == 400
    assert c.summary["region"]["volume"] == pytest.approx(400.0, rel=1e-12)
