"""Declaring configuration fields once: default, unit, range and documentation.

The scenario reader, the resolved-scenario writer and the JSON Schema are all derived from these
declarations, so a new tunable is one line in its dataclass and nothing else.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


def param(default: Any, doc: str, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
          deg: bool = False, choices: tuple[str, ...] | None = None, key: str | None = None) -> Any:
    """A dataclass field with its documentation and validation rules.

    ``deg``: stored in radians, written in files in degrees under ``<name>_deg``. ``lo``/``hi`` bound the
    value as written in the file (degrees for angles); ``lo_open`` makes the lower bound strict.
    ``key`` overrides the file key.
    """
    meta = {"doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "deg": deg, "choices": choices, "key": key}
    if deg and default is not None and not isinstance(default, tuple):
        default = math.radians(default)
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed")
    if dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def file_key(f: dataclasses.Field) -> str:
    """The key a field has in a scenario file."""
    m = f.metadata
    if m.get("key"):
        return m["key"]
    return f"{f.name}_deg" if m.get("deg") else f.name
