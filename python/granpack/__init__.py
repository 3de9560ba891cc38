"""granpack: the structure of sphere packings, from Python.

The same engine as the ``granpack`` command line: read LAMMPS/LIGGGHTS dumps (text, binary,
gzip, zstd), VTK and ``.xyzd`` files, or wrap NumPy arrays without copying them, and compute
g(r) with its peak, first minimum and coordination number, contacts and overlaps, and
Steinhardt bond order. Lengths are in the units of the data (metres for LIGGGHTS ``units si``);
a length given as a string with a ``d`` suffix (``"1.2d"``) is in mean diameters d = 2<r> of the
frame. Every result is declared once in the engine (see ``granpack.metrics()``), with its unit
and definition.

>>> import numpy as np, granpack
>>> box = granpack.Box(lo=(0, 0, 0), hi=(10, 10, 10))
>>> frame = granpack.Frame(np.random.default_rng(0).random((1000, 3)) * 10, 0.5, box)
>>> a = granpack.analyse(frame)
>>> a.summary["rdf"]["peak_g"], a.particles["q6"].shape
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import numpy as np

from ._granpack import (  # noqa: F401  (re-exported)
    AnalysisError,
    Analysis,
    Box,
    ContactFrame,
    Contacts,
    DumpError,
    Fabric,
    Frame,
    GranpackWarning,
    Rdf,
    Reader,
    Steinhardt,
    Stress,
    __version__,
    analyse,
    cli,
    generate,
    read,
    read_contacts,
    run,
    tradeoff,
)
from . import _granpack

__all__ = [
    "Box", "Frame", "Analysis", "Rdf", "Contacts", "Steinhardt", "DumpError", "AnalysisError",
    "GranpackWarning", "ContactFrame", "Fabric", "Stress",
    "read", "read_contacts", "analyse", "analyse_many", "generate", "run", "tradeoff", "cli", "metrics",
    "from_mdanalysis", "from_ovito", "from_freud", "from_ase",
]


def metrics() -> list[dict[str, Any]]:
    """Every result field: group, key, metrics.csv column (None for JSON-only fields), unit and
    definition, from the engine's one declaration of results."""
    return [
        dict(group=g, key=k, column=c, unit=u, definition=d)
        for g, k, c, u, d in _granpack.schema_fields()
    ]


class ManyFrames:
    """Result of :func:`analyse_many`: ``rdf`` (arrays, all frames summed, the command line's
    ``all`` rows), ``combined_rdf`` (its record, as ``combined_rdf`` in summary.json), ``frames``
    (per-frame records in frame order, as ``frames`` in summary.json) and ``warnings``."""

    def __init__(self, frames: list[dict], rdf: Rdf | None, warnings: list[str]):
        self.frames = frames
        self._rdf = rdf
        self.warnings = warnings

    @property
    def rdf(self) -> dict[str, np.ndarray] | None:
        return None if self._rdf is None else self._rdf.arrays

    @property
    def combined_rdf(self) -> dict | None:
        return None if self._rdf is None else self._rdf.summary

    def __repr__(self) -> str:
        return f"granpack.ManyFrames({len(self.frames)} frames)"


def _analyse_chunk(paths: list[str], indices: list[int], settings: dict) -> tuple:
    import json

    records, rdfs, warnings = _granpack.analyse_files(
        paths, ",".join(str(i) for i in indices), **settings
    )
    return [json.loads(r) for r in records], rdfs, warnings


def analyse_many(
    paths: str | Sequence[str],
    frames: Any = None,
    client: Any = None,
    chunk: int = 1,
    **settings: Any,
) -> ManyFrames:
    """Analyses many frames, on a Dask cluster when ``client`` (a ``dask.distributed.Client``)
    is given, else here. Each task reads its own frames from the files (the paths must be
    readable by the workers), ``chunk`` frames per task; the client concatenates the per-frame
    records in frame order and sums g(r) frame by frame in that order, exactly as
    ``granpack analyse`` does, so the result is the command line's bit for bit. ``settings``
    are the analysis keywords of :func:`analyse` (``granpack._granpack.analysis_keywords()``:
    the same set, parsed by the same code), plus ``radius`` (for files without one) and
    ``threads`` per task."""
    paths = [str(paths)] if isinstance(paths, (str, bytes)) or hasattr(paths, "__fspath__") else [str(p) for p in paths]
    if "l" in settings:
        settings["l"] = list(settings["l"])
    total = _granpack.frame_count(paths)
    selected = _granpack.select_frames(frames, total)
    chunks = [selected[k:k + max(1, chunk)] for k in range(0, len(selected), max(1, chunk))]
    if client is None:
        parts = [_analyse_chunk(paths, c, settings) for c in chunks]
    else:
        futures = client.map(_analyse_chunk, [paths] * len(chunks), chunks, [settings] * len(chunks), pure=False)
        parts = client.gather(futures)
    records: list[dict] = []
    rdfs: list[Rdf] = []
    warnings: list[str] = []
    for r, g, w in parts:
        records += r
        rdfs += g
        warnings += w
    # The workers cannot warn the client: their warnings come back as text and are issued
    # here, once each, as the command line prints them.
    import warnings as _warnings

    for w in dict.fromkeys(warnings):
        _warnings.warn(w, GranpackWarning, stacklevel=2)
    total_rdf = None
    for g in rdfs:
        if total_rdf is None:
            total_rdf = g
        else:
            total_rdf.add(g)
    return ManyFrames(records, total_rdf, warnings)


from ._adapters import from_ase, from_freud, from_mdanalysis, from_ovito  # noqa: E402
