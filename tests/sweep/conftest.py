"""Fixtures for the sweep tests that run real sweeps.

pytest runs with ``--import-mode=importlib``, so test modules cannot import helpers from here; the helpers are
handed out as fixtures instead. The small sweep on the process pool runs once per session and every test that
only reads its output shares it (copying the folder before changing anything).
"""

from __future__ import annotations

import contextlib
import io
import shutil
import signal
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from stack.sweep import cli
from stack.sweep.table import is_timing

DATA = Path(__file__).resolve().parent / "data"
SMALL = DATA / "small.yaml"


@dataclass(frozen=True)
class CliResult:
    """What one ``stack-sweep`` invocation returned and printed."""

    rc: int
    out: str
    err: str


def _run_cli(argv: list[str]) -> CliResult:
    """``stack.sweep.cli.main(argv)`` in this process, its output captured, the SIGTERM handler put back."""
    old = signal.getsignal(signal.SIGTERM)
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = cli.main([str(a) for a in argv])
    finally:
        signal.signal(signal.SIGTERM, old)
    return CliResult(rc, out.getvalue(), err.getvalue())


def _rows(folder: Path) -> list[dict]:
    """results.parquet of a sweep folder as a list of row dicts (read with pyarrow)."""
    return pq.read_table(Path(folder) / "results.parquet").to_pylist()


def _comparable(rows: list[dict]) -> list[dict]:
    """Rows without the timing columns (wall time, worker, folder, planning and solve times)."""
    return [{k: v for k, v in r.items() if not is_timing(k)} for r in rows]


@pytest.fixture(scope="session")
def run_cli():
    """Call as ``run_cli([...])`` -> CliResult(rc, out, err)."""
    return _run_cli


@pytest.fixture(scope="session")
def read_rows():
    """Call as ``read_rows(folder)`` -> results.parquet rows."""
    return _rows


@pytest.fixture(scope="session")
def comparable():
    """Call as ``comparable(rows)`` -> the rows without timing columns."""
    return _comparable


@pytest.fixture(scope="session")
def small_sweep() -> Path:
    """tests/sweep/data/small.yaml: 4 runs (start.x 5, 6 times seeds 0, 1) of straight.yaml."""
    return SMALL


@pytest.fixture(scope="session")
def pool_sweep(tmp_path_factory) -> tuple[Path, CliResult]:
    """The small sweep on the local process pool with 2 workers, run once: (its folder, the CLI result).

    Read only; a test that changes the folder works on :func:`copy_pool_sweep`'s copy.
    """
    folder = tmp_path_factory.mktemp("pool") / "sweep"
    res = _run_cli([SMALL, "--workers", "2", "--out", folder])
    assert res.rc == 0, res.err
    return folder, res


@pytest.fixture
def copy_pool_sweep(pool_sweep):
    """Call as ``copy_pool_sweep(dest)`` -> a copy of the pool sweep's folder at ``dest``."""

    def copy(dest: Path) -> Path:
        return Path(shutil.copytree(pool_sweep[0], dest))

    return copy
