"""Reading the stack's small YAML files (scenarios, sweeps, map_server maps, calibrations) safely: size-capped,
UTF-8, no aliases, no duplicate keys, every failure one line that names the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml


MAX_FILE_BYTES = 1_000_000
"""The largest file read: far above any real scenario, far below what would hurt."""


class _NoAliasLoader(yaml.SafeLoader):
    """Safe YAML without anchors and aliases, which are never needed here and allow "billion laughs" files."""

    def compose_node(self, parent, index):  # noqa: D401 - PyYAML hook
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.YAMLError(f"line {event.start_mark.line + 1}: YAML aliases (*{event.anchor}) are not allowed")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):  # noqa: D401 - PyYAML hook
        seen = set()
        for key_node, _ in node.value:
            key = key_node.value
            if key in seen:
                raise yaml.YAMLError(f"line {key_node.start_mark.line + 1}: duplicate key '{key}'")
            seen.add(key)
        return super().construct_mapping(node, deep)


def _yaml_message(e: yaml.YAMLError) -> str:
    """One line: what PyYAML found and where."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None)
    if mark is not None and problem:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return str(e).splitlines()[0] if str(e) else type(e).__name__


def read_yaml_file(path: str | Path, error: type[ScenarioError], what: str) -> Any:
    """The parsed YAML document of ``path``, or ``error`` naming the file: missing, a folder, too large, not
    UTF-8 or not YAML (aliases and duplicate keys refused). ``what`` names the kind of file in the messages."""
    path = Path(path)
    src = str(path)
    if not path.exists():
        raise error(src, "", "no such file")
    if path.is_dir():
        raise error(src, "", f"is a directory; give a {what} .yaml file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise error(src, "", f"larger than {MAX_FILE_BYTES} bytes; not a {what} file")
    try:
        return yaml.load(path.read_text(encoding="utf-8"), Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader
    except UnicodeDecodeError:
        raise error(src, "", "is not UTF-8 text") from None
    except yaml.YAMLError as e:
        raise error(src, "", f"is not valid YAML: {_yaml_message(e)}") from None


