"""Read speed of every input format on one 10^6-sphere packing (the format table of docs/performance.md).

Converts the LIGGGHTS %g text dump made by scripts/bench_large.sh into each format granpack
reads (written here with numpy, gzip, bz2, lzma, zstandard and meshio), analyses each with
`granpack analyse --timings` three times, and prints the median read time next to the
text dump's in the same run (a ratio, so the machine's load cancels).
Usage: python scripts/bench_formats.py GRANPACK_BINARY TEXT_DUMP
"""
import bz2
import gzip
import lzma
import os
import statistics
import subprocess
import sys
import tempfile

import meshio
import numpy as np
import zstandard

from dumps import read_text, write_lammps_binary

binary, text = sys.argv[1], sys.argv[2]


def read_seconds(path, *extra):
    times = []
    for _ in range(3):
        p = subprocess.run([binary, "analyse", path, "-q", "--timings", *extra], capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"granpack analyse {path} failed ({p.returncode}):\n{p.stderr}")
        line = next(l for l in p.stderr.splitlines() if l.startswith("timings frame"))
        times.append(float(line.split("read ")[1].split(" s")[0]))
    return statistics.median(times)


bounds, cols, data = read_text(text)
n = len(data)
idx = {c: k for k, c in enumerate(cols)}
pos = data[:, [idx["x"], idx["y"], idx["z"]]]
radius = data[:, idx["radius"]]
box = ",".join(repr(float(v)) for v in bounds.ravel()) + ",pp,pp,pp"
rows = []
with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as tmp:
    tmp = os.environ.get("GRANPACK_FORMATS_DIR", tmp)
    os.makedirs(tmp, exist_ok=True)
    base = read_seconds(text)
    rows.append(("LAMMPS/LIGGGHTS text (%g)", os.path.getsize(text), base))
    gz = os.path.join(tmp, "d.gz")
    with open(text, "rb") as f, gzip.open(gz, "wb", compresslevel=6) as g:
        g.write(f.read())
    rows.append(("text, gzip", os.path.getsize(gz), read_seconds(gz)))
    zs = os.path.join(tmp, "d.zst")
    with open(text, "rb") as f, open(zs, "wb") as z:
        z.write(zstandard.ZstdCompressor(level=3).compress(f.read()))
    rows.append(("text, zstd", os.path.getsize(zs), read_seconds(zs)))
    bz = os.path.join(tmp, "d.bz2")
    with open(text, "rb") as f, bz2.open(bz, "wb", compresslevel=9) as g:
        g.write(f.read())
    rows.append(("text, bzip2 (-9)", os.path.getsize(bz), read_seconds(bz)))
    xz = os.path.join(tmp, "d.xz")
    with open(text, "rb") as f, lzma.open(xz, "wb", preset=6) as g:
        g.write(f.read())
    rows.append(("text, xz (-6)", os.path.getsize(xz), read_seconds(xz)))
    table = os.path.join(tmp, "d.csv")
    with open(table, "w") as f:
        f.write("id,x,y,z,radius\n")
        ids = data[:, idx["id"]].astype(np.int64)
        for i, p, r in zip(ids, pos, radius):
            f.write(f"{i},{float(p[0])!r},{float(p[1])!r},{float(p[2])!r},{float(r)!r}\n")
    rows.append(("CSV table (--box)", os.path.getsize(table), read_seconds(table, "--box", box)))
    b = os.path.join(tmp, "d.bin")
    write_lammps_binary(b, bounds, cols, data)
    rows.append(("LAMMPS binary", os.path.getsize(b), read_seconds(b)))
    x = os.path.join(tmp, "d.xyzd")
    np.column_stack([pos, 2 * radius]).astype("<f8").tofile(x)
    rows.append((".xyzd (--box)", os.path.getsize(x), read_seconds(x, "--box", box)))
    mesh = meshio.Mesh(pos, [("vertex", np.arange(n).reshape(-1, 1))], point_data={"radius": radius})
    vtu = os.path.join(tmp, "d.vtu")
    meshio.write(vtu, mesh, file_format="vtu", binary=True, compression="zlib")
    rows.append(("VTK XML .vtu, binary zlib (--box)", os.path.getsize(vtu), read_seconds(vtu, "--box", box)))
    vtk = os.path.join(tmp, "d.vtk")
    meshio.write(vtk, mesh, file_format="vtk", binary=True)
    rows.append(("VTK legacy binary (--box)", os.path.getsize(vtk), read_seconds(vtk, "--box", box)))
print(f"{n} spheres; median of 3 reads each (granpack analyse --timings, 'read' stage)")
print("| format | size (MB) | read (s) | speed vs text |")
print("|---|---|---|---|")
for name, size, t in rows:
    print(f"| {name} | {size / 1e6:.0f} | {t:.3f} | {base / t:.1f}x |")
