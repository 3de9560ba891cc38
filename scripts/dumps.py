"""Dump helpers shared by the benchmark scripts: a LIGGGHTS/LAMMPS text frame read with numpy,
the same frame written as a LAMMPS binary dump, and a copy of it sorted into cells."""
import numpy as np


def read_text(path):
    """The first frame of a text dump: box bounds (3 x 2), column names and the atom rows."""
    with open(path) as f:
        lines = f.read().splitlines()
    n = int(lines[3])
    bounds = np.array([[float(v) for v in lines[5 + k].split()[:2]] for k in range(3)])
    cols = lines[8].split()[2:]
    data = np.loadtxt(lines[9:9 + n])
    return bounds, cols, data


def write_lammps_binary(path, bounds, cols, data):
    """The frame as LAMMPS writes `dump custom` in binary (the "DUMPCUSTOM" revision-2 layout:
    header integers, bounds, the column line, then the rows in two chunks, as two ranks write)."""
    n = len(data)
    with open(path, "wb") as f:
        magic = b"DUMPCUSTOM"
        f.write(np.int64(-len(magic)).tobytes() + magic + np.int32(1).tobytes() + np.int32(2).tobytes())
        f.write(np.int64(0).tobytes() + np.int64(n).tobytes() + np.int32(0).tobytes() + np.zeros(6, np.int32).tobytes())
        f.write(bounds.ravel().tobytes() + np.int32(len(cols)).tobytes())
        c = " ".join(cols).encode()
        f.write(np.int32(0).tobytes() + np.uint8(0).tobytes() + np.int32(len(c)).tobytes() + c)
        parts = np.array_split(data, 2)
        f.write(np.int32(len(parts)).tobytes())
        for part in parts:
            f.write(np.int32(part.size).tobytes() + np.ascontiguousarray(part).tobytes())


def write_cell_sorted(path, source, bounds, cols, data, cell):
    """The frame as text with its rows sorted into cubic cells of side `cell` (same units as the
    positions), cells in row-major order: the order a cell-list code visits them."""
    idx = {c: k for k, c in enumerate(cols)}
    pos = data[:, [idx["x"], idx["y"], idx["z"]]]
    c = np.floor((pos - bounds[:, 0]) / cell).astype(np.int64)
    n = c.max(axis=0) + 1
    key = (c[:, 2] * n[1] + c[:, 1]) * n[0] + c[:, 0]
    with open(source) as f:
        head = [next(f) for _ in range(9)]
    fmt = ["%d" if name in ("id", "type") else "%.9g" for name in cols]
    with open(path, "w") as out:
        out.writelines(head)
        np.savetxt(out, data[np.argsort(key, kind="stable")], fmt=fmt)
