"""results.jsonl: one JSON record per finished run, appended and flushed as it arrives, read back to resume.

A line is written whole and synced before the next run's result is taken, so an interrupt or a crash loses at
most the line being written; a torn last line is skipped on reading and sealed off with a newline before new
lines are appended, so it never corrupts the next record.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from stack.sinks.files import json_ready

DONE = ("ok",)
"""Statuses that count as finished: a resumed sweep skips these runs and runs the others (errors) again."""


@dataclass(frozen=True, slots=True)
class Records:
    """What a results file holds."""

    by_key: dict
    """Run key -> its record (a finished one over an error, a later one over an earlier one)."""
    lines: int
    """Records read."""
    bad_lines: int
    """Lines that were not JSON records (a torn last line after a crash)."""

    def done(self) -> set[str]:
        """Keys of finished runs."""
        return {k for k, r in self.by_key.items() if r.get("status") in DONE}


def read_records(path: Path) -> Records:
    """All records of a results file (empty when it does not exist)."""
    by_key: dict = {}
    lines = bad = 0
    if not path.exists():
        return Records(by_key, 0, 0)
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                bad += 1
                continue
            if not isinstance(rec, dict) or "key" not in rec:
                bad += 1
                continue
            lines += 1
            old = by_key.get(rec["key"])
            if old is None or rec.get("status") in DONE or old.get("status") not in DONE:
                by_key[rec["key"]] = rec
    return Records(by_key, lines, bad)


class ResultWriter:
    """Appends records to a results file; a context manager."""

    def __init__(self, path: Path):
        self._path = Path(path)
        if self._path.exists() and self._path.stat().st_size:
            with open(self._path, "rb") as f:
                f.seek(-1, os.SEEK_END)
                torn = f.read(1) != b"\n"
        else:
            torn = False
        self._f = open(self._path, "a", encoding="utf-8")
        if torn:
            self._f.write("\n")

    def append(self, record: dict) -> None:
        """Write one record as one line and push it to the disk."""
        self._f.write(json.dumps(json_ready(record), separators=(",", ":")) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    def __enter__(self) -> "ResultWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
