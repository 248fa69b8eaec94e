"""The error of an unusable scenario, apart from the reader: a command can catch it before importing the reader."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario file that cannot be used; names the file, the key path and what was expected."""

    def __init__(self, source: str, key: str, message: str):
        self.source, self.key, self.message = source, key, message
        shown = [_printable(part) for part in (source, key, message)]
        super().__init__(f"{shown[0]}: {shown[1]}: {shown[2]}" if key else f"{shown[0]}: {shown[2]}")


def _printable(text: str) -> str:
    """``text`` with control characters escaped: a key from the file may hold a newline, a message may not."""
    return text if text.isprintable() else text.encode("unicode_escape").decode("ascii")
