"""Inputs are borrowed, results own Rust buffers, bad files raise DumpError with file and line
(the CLI's message), and Ctrl-C interrupts a long analysis."""
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import granpack
from conftest import FIXTURES, as_flags, run_cli


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_frame_borrows_its_arrays_without_copying():
    n = 1_000_000
    pos = np.random.default_rng(1).random((n, 3)) * 100.0
    rad = np.full(n, 0.5)
    before = rss_bytes()
    frame = granpack.Frame(pos, rad, granpack.Box((0, 0, 0), (100, 100, 100)))
    grown = rss_bytes() - before
    assert frame.borrows_arrays
    assert frame.positions is pos and frame.radii is rad
    # The inputs are 32 MB; the frame adds its ids (8 MB), never a copy of the arrays.
    assert grown < 16e6, grown
    assert np.shares_memory(frame.positions, pos)


def test_other_dtypes_are_converted_once_and_outside_points_wrapped_on_a_copy():
    pos32 = (np.random.default_rng(2).random((100, 3)) * 10).astype(np.float32)
    f = granpack.Frame(pos32, 0.5, granpack.Box((0, 0, 0), (10, 10, 10)))
    assert f.positions.dtype == np.float64 and f.positions is not pos32
    pos = np.random.default_rng(3).random((100, 3)) * 10
    pos[0, 0] = 11.0
    f = granpack.Frame(pos, 0.5, granpack.Box((0, 0, 0), (10, 10, 10)))
    assert np.isclose(f.positions[0, 0], 1.0) and pos[0, 0] == 11.0


def test_results_own_rust_buffers():
    frame = next(iter(granpack.read(str(FIXTURES / "fcc_4.dump"))))
    a = granpack.analyse(frame)
    for arr in list(a.particles.values()) + list(a.rdf.values()):
        if arr is None:
            continue
        assert not arr.flags.owndata and type(arr.base).__name__ == "PySliceContainer"


def test_bad_arrays_are_refused_with_the_argument_named():
    box = granpack.Box((0, 0, 0), (10, 10, 10))
    with pytest.raises(ValueError, match="radii"):
        granpack.Frame(np.zeros((3, 3)), [0.5, -1.0, 0.5], box)
    with pytest.raises(ValueError, match="positions"):
        granpack.Frame(np.zeros((3, 2)), 0.5, box)
    with pytest.raises(ValueError, match="ids"):
        granpack.Frame(np.zeros((2, 3)), 0.5, box, ids=[1, 1])
    with pytest.raises(ValueError, match="box"):
        granpack.Box((0, 0, 0), (0, 1, 1))


@pytest.mark.parametrize("name", sorted(p.name for p in (FIXTURES / "bad").iterdir()))
def test_bad_files_raise_dump_error_with_the_cli_message(name):
    path = FIXTURES / "bad" / name
    cli = run_cli("analyse", "-q", path, check=False)
    try:
        frames = list(granpack.read(str(path)))
    except granpack.DumpError as e:
        assert cli.returncode == 1
        assert e.file == str(path)
        assert as_flags(str(e)) in cli.stderr
        if e.line:
            assert f"{path}:{e.line}:" in str(e)
        return
    # Read fine: then the CLI either analysed it or refused the analysis, as the API does.
    for f in frames:
        if cli.returncode == 0:
            granpack.analyse(f)
        else:
            with pytest.raises((granpack.AnalysisError, ValueError)):
                granpack.analyse(f)


def test_ctrl_c_interrupts_an_analysis():
    script = textwrap.dedent(
        """
        import os, signal, threading, numpy as np, granpack
        n = 1_500_000
        pos = np.random.default_rng(0).random((n, 3)) * 120.0
        f = granpack.Frame(pos, 0.5, granpack.Box((0, 0, 0), (120, 120, 120)))
        threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            granpack.analyse(f, rmax="5d")
            print("finished")
        except KeyboardInterrupt:
            print("interrupted")
        """
    )
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.stdout.strip() == "interrupted", p.stdout + p.stderr


def test_ctrl_c_stops_the_voronoi_stage_and_the_next_call_runs():
    # The radical Voronoi stage (seconds at 10^6 spheres) polls the stop request per chunk of
    # cells; the request is cleared once the interrupted call has returned.
    script = textwrap.dedent(
        """
        import os, signal, threading, numpy as np, granpack
        n = 400_000
        pos = np.random.default_rng(0).random((n, 3)) * 80.0
        f = granpack.Frame(pos, 0.5, granpack.Box((0, 0, 0), (80, 80, 80)))
        threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            granpack.analyse(f, voronoi=True, rmax="1.5d")
            print("finished")
        except KeyboardInterrupt:
            print("interrupted")
        small = granpack.Frame(pos[:2000] / 10, 0.5, granpack.Box((0, 0, 0), (8, 8, 8)))
        a = granpack.analyse(small, voronoi=True, rmax="1.5d")
        print("then", a.summary["voronoi"]["cells"])
        """
    )
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.stdout.split() == ["interrupted", "then", "2000"], p.stdout + p.stderr
