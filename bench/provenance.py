"""What a benchmark records about its own run: the command that actually ran, the commit and the machine's load.

Every benchmark imports this module before ``stack``, and importing it puts the checkout it lives in ahead of an
installed ``stack``: run from a second work tree with the first one's editable install, a benchmark had measured
the other tree's code under this tree's commit (it happened, in bench/nmpc.py).
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
"""The checkout this benchmark lives in."""
if sys.path[:1] != [str(ROOT)]:
    sys.path.insert(0, str(ROOT))


def command() -> str:
    """The command line of this process as it ran (interpreter, script and arguments), shell-quoted."""
    return shlex.join([sys.executable, *sys.argv])


def git_commit() -> str:
    """The commit the benchmark ran on ('unknown' outside a git checkout), with '+dirty' for local changes."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head.stdout.strip() + ("+dirty" if dirty else "")


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (None where the OS has none): times taken under load say so."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None
