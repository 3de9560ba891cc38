"""Shared paths for the granpack Python checks.

The command line compared against is $GRANPACK_BIN, or target/release/granpack of this
checkout (scripts/test.sh builds it before running pytest)."""
import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "fixtures"
BIN = Path(os.environ.get("GRANPACK_BIN", REPO / "target" / "release" / "granpack"))

# Every dump fixture (the bad ones are checked for their errors).
DUMPS = sorted(p.name for p in FIXTURES.glob("*.dump"))


@pytest.fixture(scope="session")
def cli_bin():
    assert BIN.is_file(), f"{BIN} missing: build it with cargo build --release"
    return BIN


def run_cli(*args, check=True):
    p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def as_flags(message):
    """A Python message with its keyword arguments spelled as the command line's flags
    (``rmax=`` as ``--rmax``, ``box=L`` as ``--box L``): the library words both the same."""
    import re

    from granpack import _granpack

    keywords = set(_granpack.analysis_keywords()) | {"radius", "box", "frames", "set"}

    def flag(m):
        if m.group(1) not in keywords:
            return m.group(0)
        name = "--" + m.group(1).replace("_", "-")
        return name + (" " + m.group(2) if m.group(2) else "")

    return re.sub(r"(?<![\w.])([a-z][a-z_]*)=([^\s,;)]*)", flag, message)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def number(cell):
    """A CSV cell as the CLI writes it: empty for undefined (NaN)."""
    return float("nan") if cell == "" else float(cell)


def cli_outputs(tmp_path, files, *flags):
    out = tmp_path / "cli"
    run_cli("analyse", "-q", *files, "--out", out, *flags)
    summary = json.loads((out / "summary.json").read_text())
    return out, summary


def same(a, b):
    """Bit-for-bit equality of float arrays, NaN equal to NaN."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
