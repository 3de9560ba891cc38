"""Frames from other packages' objects; each package is imported only when its adapter is
called. ``Frame.from_mdanalysis`` etc. call these."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._granpack import Box, Frame


def from_mdanalysis(universe_or_atomgroup: Any, radius: Any = None, periodic: Any = None) -> Frame:
    """The current timestep of an MDAnalysis Universe or AtomGroup. ``radius``: one number, an
    array per atom, or None to use the atoms' ``radii`` attribute. Orthogonal and triclinic
    boxes (MDAnalysis lengths and angles) become a granpack Box from the origin.

    ``periodic``: three booleans, which axes are periodic (``(True, True, False)`` for a bed
    walled along z). MDAnalysis keeps no boundary flags, so without it every axis is taken as
    periodic and a ``granpack.GranpackWarning`` says so."""
    import MDAnalysis  # noqa: F401  (imported only when called)

    if periodic is None:
        import warnings

        from ._granpack import GranpackWarning

        warnings.warn(
            "from_mdanalysis: MDAnalysis keeps no boundary flags, so every axis is taken as "
            "periodic; pass periodic=(True, True, False) (for example) for a box with walls",
            GranpackWarning,
            stacklevel=2,
        )
        periodic = (True, True, True)
    periodic = tuple(bool(p) for p in periodic)

    ag = getattr(universe_or_atomgroup, "atoms", universe_or_atomgroup)
    ts = ag.universe.trajectory.ts
    if radius is None:
        radius = ag.radii
    dims = ts.dimensions
    if dims is None:
        raise ValueError("the MDAnalysis timestep has no box: give the universe dimensions")
    a, b, c, alpha, beta, gamma = (float(x) for x in dims)
    if abs(alpha - 90) < 1e-9 and abs(beta - 90) < 1e-9 and abs(gamma - 90) < 1e-9:
        box = Box((0, 0, 0), (a, b, c), periodic)
    else:
        from MDAnalysis.lib.mdamath import triclinic_vectors

        v = triclinic_vectors(dims)
        box = Box((0, 0, 0), (v[0][0], v[1][1], v[2][2]), periodic, (v[1][0], v[2][0], v[2][1]))
    return Frame(np.asarray(ag.positions, dtype=np.float64), radius, box,
                 ids=np.asarray(ag.ids), timestep=int(getattr(ts, "data", {}).get("step", ts.frame) or 0))


def from_ovito(data_collection: Any, periodic: Any = None) -> Frame:
    """An OVITO DataCollection (``pipeline.compute()``): positions, radii (the ``Radius``
    property), identifiers and types, and the simulation cell with its PBC flags.
    ``periodic``: three booleans that replace the cell's PBC flags (None keeps them)."""
    p = data_collection.particles
    cell = np.asarray(data_collection.cell[...])
    origin = cell[:, 3]
    lengths = (cell[0, 0], cell[1, 1], cell[2, 2])
    tilt = (cell[0, 1], cell[0, 2], cell[1, 2])
    pbc = tuple(bool(x) for x in (periodic or data_collection.cell.pbc))
    box = Box(tuple(origin), tuple(origin + np.asarray(lengths)), pbc, tilt)
    keys = list(p.keys())
    radius = np.asarray(p["Radius"]) if "Radius" in keys else None
    if radius is None:
        raise ValueError("the OVITO particles have no Radius property")
    ids = np.asarray(p["Particle Identifier"]) if "Particle Identifier" in keys else None
    types = np.asarray(p["Particle Type"]) if "Particle Type" in keys else None
    return Frame(np.asarray(p.positions, dtype=np.float64), radius, box, ids=ids, types=types,
                 timestep=int(data_collection.attributes.get("Timestep", 0)))


def from_freud(box: Any, points: Any, radii: Any, ids: Any = None) -> Frame:
    """A freud box (``freud.box.Box``, centred on the origin, periodic as its ``periodic``
    flags say) with points and radii. Tilted freud boxes (xy, xz, yz as fractions of the
    lengths) become LAMMPS tilt factors."""
    import freud  # noqa: F401

    L = np.asarray(box.L, dtype=np.float64)
    lo = -L / 2
    tilt = (box.xy * L[1], box.xz * L[2], box.yz * L[2])
    return Frame(points, radii, Box(tuple(lo), tuple(lo + L), tuple(bool(x) for x in box.periodic), tilt), ids=ids)


def from_ase(atoms: Any, radius: Any = None) -> Frame:
    """An ASE Atoms object: positions, periodic flags and an upper-triangular (LAMMPS-like)
    cell from the origin. ``radius``: one number, an array, or None for the ``radii`` array of
    the atoms (``atoms.arrays["radii"]``)."""
    import ase  # noqa: F401

    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    if abs(cell[0, 1]) > 0 or abs(cell[0, 2]) > 0 or abs(cell[1, 2]) > 0:
        raise ValueError("ASE cell is not in LAMMPS (lower-triangular rows a, b, c) form: rotate it first")
    if radius is None:
        radius = atoms.arrays.get("radii")
        if radius is None:
            raise ValueError("give radius=… (the Atoms object has no radii array)")
    box = Box((0, 0, 0), (cell[0, 0], cell[1, 1], cell[2, 2]), tuple(bool(x) for x in atoms.pbc),
              (cell[1, 0], cell[2, 0], cell[2, 1]))
    ids = atoms.arrays.get("id")
    return Frame(np.asarray(atoms.positions, dtype=np.float64), radius, box, ids=ids)
