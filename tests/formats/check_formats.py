"""Every input format granpack reads, written by an independent writer, read back exactly.

Each file is written here, in Python (numpy for the binary layouts, the standard library's gzip,
the `zstandard` package, `meshio` for VTK), from one set of particles; granpack analyses it with --positions and
its particles.csv must hold the same ids, positions and radii as for the plain-text dump of the
same particles (bit for bit: every format stores doubles or shortest round-trip decimals). Broken
files must fail with exit status 1 and a message naming the file and where (line or byte).

Usage: python check_formats.py GRANPACK_BINARY
Prints one line per check and closes with 'N passed, M failed'.
"""
import csv
import gzip
import os
import subprocess
import sys
import tempfile

import meshio
import numpy as np
import zstandard

BINARY = sys.argv[1]
results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(f"{'PASS' if ok else 'FAIL'} {name}{': ' + detail if detail else ''}")


def particles(path, *extra):
    with tempfile.TemporaryDirectory() as out:
        p = subprocess.run([BINARY, "analyse", path, "-q", "--positions", "--out", out, *extra],
                           capture_output=True, text=True)
        if p.returncode != 0:
            return None, p.stderr
        with open(os.path.join(out, "particles.csv")) as f:
            rows = list(csv.DictReader(f))
    return rows, ""


def frames():
    """Two frames of random spheres in a 10 x 12 x 14 box: ids shuffled, polydisperse."""
    rng = np.random.default_rng(7)
    out = []
    for step in (0, 500):
        n = 300
        ids = rng.permutation(n) + 1
        pos = rng.random((n, 3)) * np.array([10.0, 12.0, 14.0])
        radius = rng.uniform(0.2, 0.35, n)
        out.append((step, ids, pos, radius))
    return out


def write_text(path, data, flags="pp pp ff", tilt=None):
    with open(path, "w") as f:
        for step, ids, pos, radius in data:
            f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(ids)}\n")
            if tilt is None:
                f.write(f"ITEM: BOX BOUNDS {flags}\n0.0 10.0\n0.0 12.0\n0.0 14.0\n")
            else:
                xy, xz, yz = tilt
                f.write(f"ITEM: BOX BOUNDS xy xz yz {flags}\n")
                f.write(f"{min(0, xy, xz, xy + xz)!r} {10.0 + max(0, xy, xz, xy + xz)!r} {xy!r}\n")
                f.write(f"{min(0.0, yz)!r} {12.0 + max(0.0, yz)!r} {xz!r}\n0.0 14.0 {yz!r}\n")
            f.write("ITEM: ATOMS id type x y z radius\n")
            for i, p, r in zip(ids, pos, radius):
                f.write(f"{int(i)} 1 {float(p[0])!r} {float(p[1])!r} {float(p[2])!r} {float(r)!r}\n")


def write_binary(path, data, flags="pp pp ff", tilt=None, chunks=3, revision=2, magic=b"DUMPCUSTOM"):
    """The layout of LAMMPS `dump custom ... .bin` (DumpCustom::header_binary, binary2txt)."""
    code = {"p": 0, "f": 1, "s": 2, "m": 3}
    with open(path, "wb") as f:
        for step, ids, pos, radius in data:
            if magic is not None:
                f.write(np.int64(-len(magic)).tobytes() + magic)
                f.write(np.int32(1).tobytes() + np.int32(revision).tobytes())
            f.write(np.int64(step).tobytes() + np.int64(len(ids)).tobytes())
            f.write(np.int32(0 if tilt is None else 1).tobytes())
            f.write(np.array([code[c] for c in flags.replace(" ", "")], dtype=np.int32).tobytes())
            if tilt is None:
                f.write(np.array([0.0, 10.0, 0.0, 12.0, 0.0, 14.0]).tobytes())
            else:
                xy, xz, yz = tilt
                f.write(np.array([min(0, xy, xz, xy + xz), 10.0 + max(0, xy, xz, xy + xz),
                                  min(0.0, yz), 12.0 + max(0.0, yz), 0.0, 14.0, xy, xz, yz]).tobytes())
            cols = b"id type x y z radius"
            f.write(np.int32(6).tobytes())
            if magic is not None and revision > 1:
                units = b"si"
                f.write(np.int32(len(units)).tobytes() + units)
                f.write(np.uint8(1).tobytes() + np.float64(step * 1e-6).tobytes())
                f.write(np.int32(len(cols)).tobytes() + cols)
            values = np.column_stack([ids.astype(float), np.ones(len(ids)), pos, radius])
            parts = np.array_split(values, chunks)
            f.write(np.int32(len(parts)).tobytes())
            for part in parts:
                f.write(np.int32(part.size).tobytes() + np.ascontiguousarray(part).tobytes())


def same(rows_a, rows_b):
    if rows_a is None or rows_b is None or len(rows_a) != len(rows_b):
        return False
    keys = ["frame", "id", "x", "y", "z", "radius"]
    return all(all(a[k] == b[k] for k in keys) for a, b in zip(rows_a, rows_b))


def same_one_frame(ref, got, ids=True, rel=0.0):
    """The first frame of `ref` against a single-frame file's rows: positions and radii exact
    (binary files), or to `rel` relative (ASCII writers that round, e.g. meshio's %.11e)."""
    if got is None:
        return False
    first = [r for r in ref if r["frame"] == "0"]
    if len(first) != len(got):
        return False
    for a, b in zip(first, got):
        if ids and a["id"] != b["id"]:
            return False
        for k in ["x", "y", "z", "radius"]:
            x, y = float(a[k]), float(b[k])
            if abs(x - y) > rel * abs(x):
                return False
    return True


def vtk_checks(tmp, data, ref):
    step, ids, pos, radius = data[0]
    box = ["--box", "0,10,0,12,0,14,pp,pp,ff"]
    cells = [("vertex", np.arange(len(ids)).reshape(-1, 1))]
    mesh = meshio.Mesh(pos, cells, point_data={"radius": radius, "id": ids.astype(np.float64)})
    for name, kw in [("ascii.vtu", dict(binary=False)), ("zlib.vtu", dict(binary=True, compression="zlib")),
                     ("raw.vtu", dict(binary=True, compression=None)), ("ascii.vtk", dict(binary=False)),
                     ("binary.vtk", dict(binary=True))]:
        path = os.path.join(tmp, name)
        if name.endswith(".vtk"):
            meshio.write(path, mesh, file_format="vtk", binary=kw["binary"])
        else:
            meshio.write(path, mesh, file_format="vtu", **kw)
        got, err = particles(path, *box)
        rel = 1e-10 if name.startswith("ascii") else 0.0
        check(f"VTK by meshio: {name}" + (" (to meshio's ASCII rounding)" if rel else " (exact)"),
              same_one_frame(ref, got, rel=rel), err)
    # LIGGGHTS dump custom/vtk: legacy ASCII POLYDATA, a VECTORS block, SCALARS radius.
    lig = os.path.join(tmp, "liggghts_1000.vtk")
    with open(lig, "w") as f:
        f.write("# vtk DataFile Version 2.0\nGenerated by LIGGGHTS\nASCII\nDATASET POLYDATA\n")
        f.write(f"POINTS {len(ids)} float\n")
        for p in pos:
            f.write(f"{float(p[0])!r} {float(p[1])!r} {float(p[2])!r}\n")
        f.write(f"VERTICES {len(ids)} {2 * len(ids)}\n" + "".join(f"1 {k}\n" for k in range(len(ids))))
        f.write(f"POINT_DATA {len(ids)}\nVECTORS v float\n" + "0 0 0\n" * len(ids))
        f.write("SCALARS id int 1\nLOOKUP_TABLE default\n" + "".join(f"{int(i)}\n" for i in ids))
        f.write("SCALARS radius float 1\nLOOKUP_TABLE default\n" + "".join(f"{float(r)!r}\n" for r in radius))
    got, err = particles(lig, *box)
    check("LIGGGHTS-style legacy POLYDATA with VECTORS and SCALARS", same_one_frame(ref, got), err)
    p = subprocess.run([BINARY, "analyse", lig, "-q"], capture_output=True, text=True)
    check("VTK without --box: refused, naming --box", p.returncode == 1 and "liggghts_1000.vtk" in p.stderr and "--box" in p.stderr,
          p.stderr.strip())
    bad = os.path.join(tmp, "cut.vtu")
    full = open(os.path.join(tmp, "zlib.vtu"), "rb").read()
    open(bad, "wb").write(full[: len(full) // 2])
    p = subprocess.run([BINARY, "analyse", bad, "-q", *box], capture_output=True, text=True)
    check("truncated .vtu: exit 1 with the file named", p.returncode == 1 and "cut.vtu" in p.stderr, p.stderr.strip())

    # packing-generation .xyzd: raw little-endian doubles x y z d, box and scale from packing.nfo.
    d = os.path.join(tmp, "pg")
    os.makedirs(d)
    xyzd = os.path.join(d, "packing.xyzd")
    np.column_stack([pos, 2 * radius]).astype("<f8").tofile(xyzd)
    got, err = particles(xyzd, "--box", "0,10,0,12,0,14,pp,pp,ff")
    check(".xyzd with --box", same_one_frame(ref, got, ids=False), err)
    p = subprocess.run([BINARY, "analyse", xyzd, "-q"], capture_output=True, text=True)
    check(".xyzd without --box or packing.nfo: refused, naming both", p.returncode == 1 and "packing.nfo" in p.stderr
          and "--box" in p.stderr, p.stderr.strip())
    with open(os.path.join(d, "packing.nfo"), "w") as f:
        f.write("N: 300\nDimensions: 10 12 14\nTheoretical Porosity: 0.9\nFinal Porosity: 0.8\n")
    got, err = particles(xyzd)
    scale = ((1 - 0.8) / (1 - 0.9)) ** (1 / 3)
    ok = got is not None and all(abs(float(g["radius"]) - r * scale) <= 1e-15 * r for g, r in zip(got, radius))
    check(".xyzd with packing.nfo: box from it, diameters times ((1-P_final)/(1-P_theory))^(1/3)", ok, err)


def table_and_xyz_checks(tmp, data, ref):
    """CSV tables (Python's csv module) and extended XYZ (ASE, read back by ASE itself)."""
    step, ids, pos, radius = data[0]
    box = ["--box", "0,10,0,12,0,14,pp,pp,ff"]
    table = os.path.join(tmp, "bed.csv")
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "x", "y", "z", "radius", "speed"])
        for i, p, r in zip(ids, pos, radius):
            w.writerow([int(i), repr(float(p[0])), repr(float(p[1])), repr(float(p[2])), repr(float(r)), 0.0])
    got, err = particles(table, *box)
    check("CSV table (csv module) with --box: columns by name", same_one_frame(ref, got), err)
    p = subprocess.run([BINARY, "analyse", table, "-q"], capture_output=True, text=True)
    check("CSV without --box: refused, saying a table stores no box", p.returncode == 1 and "bed.csv:1" in p.stderr
          and "stores no box" in p.stderr and "--box is ignored" not in p.stderr, p.stderr.strip())
    # EDEM/Rocky-style headers: quoted names with units, semicolons, diameters.
    styled = os.path.join(tmp, "export.txt")
    with open(styled, "w") as f:
        f.write("# exported particles\n")
        f.write('"Particle ID";"Position X [m]";"Position Y [m]";"Position Z [m]";"Diameter [m]"\n')
        for i, p, r in zip(ids, pos, radius):
            f.write(f"{int(i)};{float(p[0])!r};{float(p[1])!r};{float(p[2])!r};{float(2 * r)!r}\n")
    got, err = particles(styled, *box)
    check("semicolon table with quoted names, units and diameters", same_one_frame(ref, got, rel=1e-15), err)

    import ase
    import ase.io

    frames_written = []
    for step, ids_k, pos_k, radius_k in data:
        order = np.argsort(ids_k)
        atoms = ase.Atoms("H" * len(ids_k), positions=pos_k[order], cell=[10.0, 12.0, 14.0],
                          pbc=[True, True, False])
        atoms.arrays["radii"] = radius_k[order]
        atoms.arrays["id"] = ids_k[order]
        frames_written.append(atoms)
    xyz = os.path.join(tmp, "traj.extxyz")
    ase.io.write(xyz, frames_written, format="extxyz")
    back = ase.io.read(xyz, index=":", format="extxyz")
    got, err = particles(xyz)
    ok = got is not None and len(got) == 600
    if ok:
        for k, atoms in enumerate(back):
            rows = [r for r in got if r["frame"] == str(k)]
            ok &= all(int(r["id"]) == int(i) for r, i in zip(rows, atoms.arrays["id"]))
            ok &= all(abs(float(r[c]) - v[j]) <= 1e-12 * max(1.0, abs(v[j]))
                      for r, v in zip(rows, atoms.positions) for j, c in enumerate("xyz"))
            ok &= all(float(r["radius"]) == rr for r, rr in zip(rows, atoms.arrays["radii"]))
    check("extended XYZ by ASE (two frames, Lattice, pbc, radii, id): as ASE reads it", ok, err)
    with tempfile.TemporaryDirectory() as out:
        p = subprocess.run([BINARY, "analyse", xyz, "-q", "--out", out], capture_output=True, text=True)
        boundary = open(os.path.join(out, "metrics.csv")).read() if p.returncode == 0 else ""
    check("extended XYZ: pbc=\"T T F\" gives a walled z", "pp pp ff" in boundary, p.stderr.strip())
    got, err = particles(xyz, "--frames", "-1:")
    check("extended XYZ: negative --frames counts XYZ frames", got is not None and {r["frame"] for r in got} == {"1"}, err)
    plain = os.path.join(tmp, "plain.xyz")
    with open(plain, "w") as f:
        f.write(f"{len(ids)}\nplain xyz\n")
        for p in pos[np.argsort(ids)]:
            f.write(f"C {float(p[0])!r} {float(p[1])!r} {float(p[2])!r}\n")
    got, err = particles(plain, *box, "--radius", "0.3")
    check("plain XYZ with --box and --radius", got is not None and len(got) == 300, err)
    p = subprocess.run([BINARY, "analyse", plain, "-q", "--radius", "0.3"], capture_output=True, text=True)
    check("plain XYZ without --box: refused, naming --box", p.returncode == 1 and "plain.xyz:2" in p.stderr
          and "--box" in p.stderr, p.stderr.strip())

    # Files that are none of the formats: named as such, with the formats tried and first bytes.
    png = os.path.join(tmp, "picture.png")
    with open(png, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)) * 4)
    noise = os.path.join(tmp, "noise.dat")
    np.random.default_rng(3).integers(0, 256, 3200, dtype=np.uint8).tofile(noise)
    for path in [png, noise]:
        p = subprocess.run([BINARY, "analyse", path, "-q", "--box", "10"], capture_output=True, text=True)
        check(f"{os.path.basename(path)}: refused with the formats tried and its first bytes",
              p.returncode == 1 and "not a format granpack reads" in p.stderr and "first bytes" in p.stderr
              and "CSV" in p.stderr and ".xyzd file holds 32 bytes" not in p.stderr, p.stderr.strip())


def bz2_xz_checks(tmp, text, binary, ref):
    """bzip2 and xz (Python's bz2 and lzma modules) of a text dump with two frames, of a binary
    dump and of a VTK file read exactly as their originals; several streams in one file too;
    a cut or corrupt stream is refused with the file and the byte offset."""
    import bz2
    import lzma

    raw = open(text, "rb").read()
    for name, data in [("dump.bz2", bz2.compress(raw)), ("dump.lzma.xz", lzma.compress(raw)),
                       ("multi.bz2", bz2.compress(raw[:9000]) + bz2.compress(raw[9000:])),
                       ("multi.xz", lzma.compress(raw[:9000]) + b"\0" * 8 + lzma.compress(raw[9000:]))]:
        path = os.path.join(tmp, name)
        open(path, "wb").write(data)
        got, err = particles(path)
        check(f"text dump, {name} (Python {'bz2' if 'bz2' in name else 'lzma'}): as the text", same(ref, got), err)
    braw = open(binary, "rb").read()
    for name, data in [("binary.bz2", bz2.compress(braw)), ("binary.xz", lzma.compress(braw))]:
        path = os.path.join(tmp, name)
        open(path, "wb").write(data)
        got, err = particles(path)
        check(f"binary dump, {name}: as the text", same(ref, got), err)
    box = ["--box", "0,10,0,12,0,14,pp,pp,ff"]
    vtk = open(os.path.join(tmp, "binary.vtk"), "rb").read()
    plain, err0 = particles(os.path.join(tmp, "binary.vtk"), *box)
    for name, data in [("vtk.bz2", bz2.compress(vtk)), ("vtk.xz", lzma.compress(vtk))]:
        path = os.path.join(tmp, name)
        open(path, "wb").write(data)
        got, err = particles(path, *box)
        check(f"VTK, {name}: as the VTK file", plain is not None and got == plain, err0 + err)
    whole = bz2.compress(raw)
    for name, data, what in [("cut.bz2", whole[: len(whole) // 2], "is cut"),
                             ("cut.xz", lzma.compress(raw)[:15000], "is cut"),
                             ("flipped.xz", bytes(b ^ 0xFF if k == 12000 else b for k, b in enumerate(lzma.compress(raw))), "is corrupt")]:
        path = os.path.join(tmp, name)
        open(path, "wb").write(data)
        p = subprocess.run([BINARY, "analyse", path, "-q"], capture_output=True, text=True)
        ok = p.returncode == 1 and name in p.stderr and what in p.stderr and "at byte " in p.stderr
        check(f"{name}: refused, naming the file and the byte offset", ok, p.stderr.strip())


def main():
    data = frames()
    with tempfile.TemporaryDirectory() as tmp:
        text = os.path.join(tmp, "ref.dump")
        write_text(text, data)
        ref, err = particles(text)
        check("text reference dump", ref is not None and len(ref) == 600, err)

        b = os.path.join(tmp, "dump.bin")
        write_binary(b, data)
        got, err = particles(b)
        check("LAMMPS binary (revision 2, units, time, 3 chunks per frame)", same(ref, got), err)
        got, err = particles(b, "--frames", "-1:")
        check("binary: negative --frames counts binary frames", got is not None and {r["frame"] for r in got} == {"1"}, err)

        tilt = (2.5, -1.0, 3.0)
        tt = os.path.join(tmp, "tilted.dump")
        write_text(tt, data, flags="pp pp pp", tilt=tilt)
        tb = os.path.join(tmp, "tilted.bin")
        write_binary(tb, data, flags="pp pp pp", tilt=tilt)
        a, err_a = particles(tt)
        got, err = particles(tb)
        check("binary triclinic equals text triclinic", a is not None and same(a, got), err_a + err)

        gz = os.path.join(tmp, "dump.gz")
        with open(text, "rb") as f, gzip.open(gz, "wb") as g:
            g.write(f.read())
        got, err = particles(gz)
        check("gzip text, detected by content", same(ref, got), err)
        zs = os.path.join(tmp, "dump.data")  # no telling extension: detection is by content
        with open(text, "rb") as f, open(zs, "wb") as z:
            z.write(zstandard.ZstdCompressor().compress(f.read()))
        got, err = particles(zs)
        check("zstd text, detected by content", same(ref, got), err)
        zb = os.path.join(tmp, "binary.zst")
        with open(b, "rb") as f, open(zb, "wb") as z:
            z.write(zstandard.ZstdCompressor().compress(f.read()))
        got, err = particles(zb)
        check("zstd-compressed binary", same(ref, got), err)

        # Broken binary files: a clear message with the file and the byte, exit 1, earlier frames kept.
        raw = open(b, "rb").read()
        cut = os.path.join(tmp, "cut.bin")
        with open(cut, "wb") as f:
            f.write(raw[: len(raw) - 1000])
        with tempfile.TemporaryDirectory() as out:
            p = subprocess.run([BINARY, "analyse", cut, "-q", "--out", out], capture_output=True, text=True)
            kept = sum(1 for _ in open(os.path.join(out, "metrics.csv"))) - 1 if os.path.exists(os.path.join(out, "metrics.csv")) else 0
        check("truncated binary: exit 1, file and byte named, first frame kept",
              p.returncode == 1 and "cut.bin: byte " in p.stderr and "truncated" in p.stderr and kept == 1, p.stderr.strip())
        bad = bytearray(raw)
        # the boundary codes of frame 0 start after magic(8+10), endian, revision, step, natoms, triclinic
        at = 8 + 10 + 4 + 4 + 8 + 8 + 4
        bad[at:at + 4] = np.int32(9).tobytes()
        badp = os.path.join(tmp, "badcode.bin")
        open(badp, "wb").write(bytes(bad))
        p = subprocess.run([BINARY, "analyse", badp, "-q"], capture_output=True, text=True)
        check("bad boundary code: located by byte", p.returncode == 1 and f"badcode.bin: byte {at + 24}" in p.stderr
              and "boundary codes 9" in p.stderr, p.stderr.strip())
        old = os.path.join(tmp, "old.bin")
        write_binary(old, data, magic=None)
        p = subprocess.run([BINARY, "analyse", old, "-q"], capture_output=True, text=True)
        check("binary without magic string or column names: refused, not guessed", p.returncode == 1 and "old.bin" in p.stderr,
              p.stderr.strip())
        vtk_checks(tmp, data, ref)
        table_and_xyz_checks(tmp, data, ref)
        bz2_xz_checks(tmp, text, b, ref)
    passed = sum(results)
    print(f"{passed} passed, {len(results) - passed} failed")
    sys.exit(0 if passed == len(results) else 1)


main()
