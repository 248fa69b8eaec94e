"""CasADi solvers on generated C, compiled once per distinct problem and kept on disk for every later run.

The problem's functions (objective, rows and their derivatives) are generated as C from the unexpanded graph
(its stage map stays a loop, so the code stays small and compiles in seconds), compiled to a shared library
named by a hash of the problem, and loaded by every later process that builds the same problem: a later run,
a sweep worker, a replan. Without a C compiler, or when compiling fails, the solver is built on the
interpreted functions instead, with one notice; it never fails for want of a compiler.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import casadi as ca

CACHE_ENV = "STACK_CACHE_DIR"
"""Environment variable naming the cache directory (default: the user's cache directory)."""
NO_COMPILE_ENV = "STACK_NO_COMPILE"
"""Environment variable that, set to 1, keeps every solver interpreted."""


def default_directory() -> Path:
    """``$STACK_CACHE_DIR``, else ``$XDG_CACHE_HOME/trailer-stack``, else ``~/.cache/trailer-stack``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "trailer-stack"


@dataclass(slots=True)
class CodeCache:
    """Where compiled problems live, and how they are compiled.

    ``directory`` None keeps everything interpreted. ``notice`` gets one line for a compile that starts (it
    takes seconds), and one when there is no compiler or compiling failed (once per cache).
    """

    directory: Path | None
    notice: Callable[[str], None] = lambda s: None
    compiler: str = "cc"
    flags: tuple[str, ...] = ("-O1",)
    _warned: bool = field(default=False, repr=False)

    @staticmethod
    def default(notice: Callable[[str], None] = lambda s: None) -> "CodeCache":
        """The user's cache (see :func:`default_directory`), or none with ``STACK_NO_COMPILE=1``."""
        if os.environ.get(NO_COMPILE_ENV, "") == "1":
            return CodeCache(None, notice)
        return CodeCache(default_directory() / f"casadi-{ca.__version__}", notice, os.environ.get("CC", "cc"))

    def library(self, name: str, plugin: str, nlp: dict) -> Path | None:
        """The compiled library of ``plugin``'s functions of ``nlp`` (compiled now if this machine has not yet),
        or None."""
        inputs = [nlp["x"]] + ([nlp["p"]] if "p" in nlp else [])
        graph = ca.Function("nlp", inputs, [nlp["f"], nlp["g"]]).serialize()
        return self._library(name, graph, lambda tmp: _generate_solver(name, plugin, nlp, tmp))

    def nlpsol(self, name: str, plugin: str, nlp: dict, opts: dict) -> ca.Function:
        """``casadi.nlpsol`` on the compiled library of ``nlp``, or on ``nlp`` itself (expanded) without one."""
        library = self.library(name, plugin, nlp)
        if library is None:
            return ca.nlpsol(name, plugin, nlp, {**opts, "expand": True})
        return ca.nlpsol(name, plugin, str(library), {k: v for k, v in opts.items() if k != "expand"})

    def function(self, name: str, f: ca.Function) -> ca.Function:
        """``f`` on its generated code (compiled now if this machine has not yet), else ``f`` itself."""
        library = self._library(name, f.serialize(), lambda tmp: _generate_function(f, name, tmp))
        return f if library is None else ca.external(f.name(), str(library))

    def _library(self, name: str, graph: str, generate: Callable[[Path], Path]) -> Path | None:
        """The library of the problem serialised as ``graph``, compiled from ``generate(tmp)``'s C when missing;
        None when there is no directory, no compiler or the compile fails."""
        if self.directory is None:
            return None
        h = hashlib.sha256(graph.encode())  # CasADi's serialisation is deterministic: same problem, same key
        h.update(f"{ca.__version__}|{self.compiler}|{' '.join(self.flags)}".encode())
        target = self.directory / f"{name}-{h.hexdigest()[:20]}.so"
        if target.exists():
            return target
        if shutil.which(self.compiler) is None:
            self._warn(f"no C compiler ({self.compiler}): {name} runs on interpreted functions (slower)")
            return None
        self.notice(f"compiling {name} once for this machine into {self.directory} (later runs load it)")
        try:
            _build_library(target, self.compiler, self.flags, generate)
        except (OSError, subprocess.CalledProcessError) as e:
            self._warn(f"compiling {name} failed ({_first_line(e)}): it runs on interpreted functions (slower)")
            return None
        return target

    def _warn(self, line: str) -> None:
        if not self._warned:
            self._warned = True
            self.notice(line)


def _generate_solver(name: str, plugin: str, nlp: dict, tmp: Path) -> Path:
    """The C of ``plugin``'s functions of ``nlp`` in ``tmp``."""
    # Unexpanded: the generated code keeps a stage map as a loop (an expanded problem is ten times the code).
    solver = ca.nlpsol(name, plugin, nlp, {"expand": False})
    cwd = os.getcwd()
    try:
        os.chdir(tmp)  # generate_dependencies writes into the working directory
        solver.generate_dependencies(f"{name}.c")
    finally:
        os.chdir(cwd)
    return tmp / f"{name}.c"


def _generate_function(f: ca.Function, name: str, tmp: Path) -> Path:
    """``f`` as C in ``tmp``."""
    gen = ca.CodeGenerator(f"{name}.c")
    gen.add(f)
    cwd = os.getcwd()
    try:
        os.chdir(tmp)
        gen.generate()
    finally:
        os.chdir(cwd)
    return tmp / f"{name}.c"


def _build_library(target: Path, compiler: str, flags: tuple[str, ...], generate: Callable[[Path], Path]) -> None:
    """Generate C with ``generate(tmp)`` and compile it into ``target`` (atomically: concurrent workers compiling
    the same problem each write their own file and the last rename wins, with identical content)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        source = generate(Path(tmp))
        built = Path(tmp) / target.name
        subprocess.run([compiler, "-fPIC", "-shared", *flags, str(source), "-o", str(built)], check=True,
                       capture_output=True, text=True)
        os.replace(built, target)


def _first_line(e: Exception) -> str:
    text = getattr(e, "stderr", None) or str(e)
    return text.strip().splitlines()[0] if text.strip() else type(e).__name__
