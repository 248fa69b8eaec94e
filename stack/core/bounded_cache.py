"""A small least-recently-used cache of values built on demand (solvers, kernels): bounded, keyed by what the
value is built from."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass(slots=True)
class BoundedCache:
    """At most ``size`` values; the least recently used one is dropped to make room."""

    size: int = 8
    _values: OrderedDict = field(default_factory=OrderedDict, repr=False)

    def get(self, key: Any, build: Callable[[], Any], keep: Callable[[Any], bool] = lambda value: True) -> Any:
        """The value for ``key``, from ``build()`` on first use; a built value for which ``keep`` is False is returned
        without being kept (the next call builds again)."""
        if key in self._values:
            self._values.move_to_end(key)
            return self._values[key]
        value = build()
        if not keep(value):
            return value
        self._values[key] = value
        while len(self._values) > self.size:
            self._values.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._values)
