"""CasADi solvers on generated C, compiled once per distinct problem and kept on disk for every later run.

The problem's functions (objective, rows and their derivatives) are generated as C, compiled to a shared
library named by a hash of the problem, and loaded by every later process that builds the same problem: a
later run, a sweep worker, a replan. The hash covers the serialised problem graph (CasADi's serialisation is
deterministic), the solver plugin, CasADi's version, the machine, the compiler and its flags, so a library is
never loaded for another problem or another platform. Without a C compiler, when compiling fails, or when a
library will not load, the solver is built on the interpreted functions instead, with one notice: it never
fails for want of a compiler.

With ``background`` a missing library is compiled by a detached compiler process while this process goes on with
the interpreted functions: a first run on a fresh machine shows its result without waiting for the compiler, and
the runs after it load what it left. Without, the library is compiled before the call returns (a sweep, whose
workers keep their solvers for every run, wants the compiled ones from the start).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import casadi as ca

CACHE_ENV = "STACK_CACHE_DIR"
"""Environment variable naming the cache directory (default: the user's cache directory)."""
NO_COMPILE_ENV = "STACK_NO_COMPILE"
"""Environment variable that, set to 1, keeps every solver interpreted."""
LAYOUT_VERSION = 1
"""Part of every key: raise it when the way code is generated or compiled here changes."""
COMPILE_TIMEOUT = 900.0
"""A compile running longer than this [s] counts as failed."""

# CasADi writes a solver's generated code into the working directory, which is the process's, not the
# thread's: code generation holds this lock so that two threads (Dask threads, say) never swap directories
# under each other. The one piece of process state here, on purpose.
_CWD_LOCK = threading.Lock()


def default_directory() -> Path | None:
    """``$STACK_CACHE_DIR``, else ``$XDG_CACHE_HOME/trailer-stack``, else ``~/.cache/trailer-stack``; None
    when there is no home directory to put it in."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "trailer-stack"
    try:
        return Path.home() / ".cache" / "trailer-stack"
    except RuntimeError:
        return None


@dataclass(slots=True)
class CodeCache:
    """Where compiled problems live, and how they are compiled.

    ``directory`` None keeps everything interpreted. ``notice`` gets one line for a compile that starts (it
    takes seconds), and one when there is no compiler or compiling or loading failed (once per cache; a
    problem that failed is not tried again by the same cache).
    """

    directory: Path | None
    notice: Callable[[str], None] = lambda s: None
    compiler: str = "cc"
    flags: tuple[str, ...] = ("-O1",)
    background: bool = False
    """Compile a missing library in a detached process and go on interpreted (see the module docstring)."""
    _warned: bool = field(default=False, repr=False)
    _failed: set = field(default_factory=set, repr=False)

    @staticmethod
    def default(notice: Callable[[str], None] = lambda s: None, background: bool = False) -> "CodeCache":
        """The user's cache (see :func:`default_directory`), or none with ``STACK_NO_COMPILE=1``."""
        base = default_directory()
        if os.environ.get(NO_COMPILE_ENV, "") == "1" or base is None:
            return CodeCache(None, notice)
        return CodeCache(base / f"casadi-{ca.__version__}", notice, os.environ.get("CC", "cc"), background=background)

    def library(self, name: str, plugin: str, nlp: dict) -> Path | None:
        """The compiled library of ``plugin``'s functions of ``nlp`` (compiled now if this machine has not yet),
        or None."""
        inputs = [nlp["x"]] + ([nlp["p"]] if "p" in nlp else [])
        graph = ca.Function("nlp", inputs, [nlp["f"], nlp["g"]]).serialize()
        return self._library(name, f"nlpsol {plugin}", graph, lambda tmp: _generate_solver(name, plugin, nlp, tmp))

    def nlpsol(self, name: str, plugin: str, nlp: dict, opts: dict) -> ca.Function:
        """``casadi.nlpsol`` on the compiled library of ``nlp``, or on ``nlp`` itself (expanded) without one."""
        library = self.library(name, plugin, nlp)
        if library is not None:
            try:
                return ca.nlpsol(name, plugin, str(library), {k: v for k, v in opts.items() if k != "expand"})
            except RuntimeError as e:
                self._give_up(library, f"loading {library.name} failed ({_first_line(e)})")
        return ca.nlpsol(name, plugin, nlp, {**opts, "expand": True})

    def function(self, name: str, f: ca.Function) -> ca.Function:
        """``f`` on its generated code (compiled now if this machine has not yet), else ``f`` itself."""
        library = self._library(name, "function", f.serialize(), lambda tmp: _generate_function(f, name, tmp))
        if library is not None:
            try:
                return ca.external(f.name(), str(library))
            except RuntimeError as e:
                self._give_up(library, f"loading {library.name} failed ({_first_line(e)})")
        return f

    def _library(self, name: str, kind: str, graph: str, generate: Callable[[Path], Path]) -> Path | None:
        """The library of the problem serialised as ``graph``, compiled from ``generate(tmp)``'s C when missing;
        None when there is no directory or compiler, or it failed before."""
        if self.directory is None:
            return None
        h = hashlib.sha256(graph.encode())
        h.update(f"{kind}|{ca.__version__}|{platform.machine()}|{platform.system()}|{self.compiler}|"
                 f"{' '.join(self.flags)}|{LAYOUT_VERSION}".encode())
        target = self.directory / f"{name}-{h.hexdigest()[:20]}.so"
        if target in self._failed:
            return None
        if target.exists():
            return target
        if shutil.which(self.compiler) is None:
            self._give_up(target, f"no C compiler ({self.compiler})")
            return None
        if self.background:
            self._compile_behind(name, kind, graph, target)
            return None
        self.notice(f"compiling {name} once for this machine into {self.directory} (later runs load it)")
        try:
            _build_library(target, self.compiler, self.flags, generate)
        except (OSError, subprocess.SubprocessError) as e:
            self._give_up(target, f"compiling {name} failed ({_first_line(e)})")
            return None
        return target

    def _compile_behind(self, name: str, kind: str, graph: str, target: Path) -> None:
        """Start a detached process that generates and compiles ``target`` from the problem serialised as ``graph``
        (unless one is under way, from any process), and note it once; this process goes on with the interpreted
        functions (``target`` is not looked for again by this cache). Generating the C is left to that process
        too: for the tracker and the refinement it took seconds of the first run (measured 5.5 s of 12)."""
        self._failed.add(target)
        lock = target.with_suffix(".building")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            if lock.exists() and time.time() - lock.stat().st_mtime < COMPILE_TIMEOUT:
                return  # another process is compiling it
            lock.write_text(str(os.getpid()))
            tmp = Path(tempfile.mkdtemp(prefix="building-", dir=target.parent))
            (tmp / "graph.casadi").write_text(graph)
            spec = {"name": name, "kind": kind, "graph": str(tmp / "graph.casadi"), "target": str(target),
                    "compiler": self.compiler, "flags": list(self.flags), "tmp": str(tmp), "lock": str(lock)}
            (tmp / "spec.json").write_text(json.dumps(spec))
            # Niced, and one at a time (see build_from_spec): on a two-core machine, compilers started side by side
            # took the run's own core and made its interpreted refinement 2.7 times as slow (measured).
            subprocess.Popen(["nice", "-n", "19", sys.executable, "-m", "stack.optim.compiled", str(tmp / "spec.json")],
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True, env={**os.environ, NO_COMPILE_ENV: "0"})
        except OSError as e:
            self.notice(f"compiling {name} failed ({_first_line(e)}): running on interpreted functions (slower)")
            lock.unlink(missing_ok=True)
            return
        if not self._warned:
            self._warned = True
            self.notice(f"compiling {name} for this machine in the background into {self.directory}: this run is "
                        "interpreted (slower), later runs load the compiled code")

    def wait_for_background(self, timeout: float = COMPILE_TIMEOUT, poll: float = 0.5) -> bool:
        """Wait until no detached compile (of any process) is under way in this cache's directory; False when one
        still was after ``timeout`` [s]."""
        if self.directory is None:
            return True
        deadline = time.monotonic() + timeout
        while True:
            busy = [lock for lock in self.directory.glob("*.building")
                    if time.time() - lock.stat().st_mtime < COMPILE_TIMEOUT]
            if not busy:
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(poll)

    def _give_up(self, target: Path, why: str) -> None:
        """Remember that ``target`` is not to be used, and say so once per cache."""
        self._failed.add(target)
        if not self._warned:
            self._warned = True
            self.notice(f"{why}: running on interpreted functions (slower)")


def _generate_solver(name: str, plugin: str, nlp: dict, tmp: Path) -> Path:
    """The C of ``plugin``'s functions of ``nlp`` in ``tmp``."""
    # Unexpanded: the generated code keeps a stage map as a loop (an expanded problem is ten times the code).
    solver = ca.nlpsol(name, plugin, nlp, {"expand": False})
    with _CWD_LOCK:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)  # generate_dependencies takes a bare file name and writes into the working directory
            solver.generate_dependencies(f"{name}.c")
        finally:
            os.chdir(cwd)
    return tmp / f"{name}.c"


def _generate_function(f: ca.Function, name: str, tmp: Path) -> Path:
    """``f`` as C in ``tmp``."""
    gen = ca.CodeGenerator(f"{name}.c")
    gen.add(f)
    gen.generate(f"{tmp}{os.sep}")
    return tmp / f"{name}.c"


def _build_library(target: Path, compiler: str, flags: tuple[str, ...], generate: Callable[[Path], Path]) -> None:
    """Generate C with ``generate(tmp)`` and compile it into ``target`` (atomically: concurrent workers compiling
    the same problem each write their own file and the last rename wins, with identical content)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="building-", dir=target.parent) as tmp:
        source = generate(Path(tmp))
        built = Path(tmp) / target.name
        subprocess.run([compiler, "-fPIC", "-shared", *flags, str(source), "-o", str(built)], check=True,
                       capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
        os.replace(built, target)


def _first_line(e: Exception) -> str:
    text = getattr(e, "stderr", None) or str(e)
    text = text if isinstance(text, str) else text.decode(errors="replace")
    return text.strip().splitlines()[0] if text.strip() else type(e).__name__


def build_from_spec(spec: dict) -> None:
    """What :meth:`CodeCache._compile_behind`'s detached process does: the problem back from its serialised graph,
    its C generated and compiled into the spec's target (atomically), the sources and the lock removed."""
    tmp, lock = Path(spec["tmp"]), Path(spec["lock"])
    queue = open(Path(spec["target"]).parent / ".compile-queue", "w")  # noqa: SIM115 - held until the process ends
    fcntl.flock(queue, fcntl.LOCK_EX)  # one detached compile at a time: the others wait their turn here
    try:
        f = ca.Function.deserialize(Path(spec["graph"]).read_text())
        name, kind = spec["name"], spec["kind"]
        if kind.startswith("nlpsol "):
            sym = ca.SX.sym if f.is_a("SXFunction") else ca.MX.sym  # the graph's own kind, as it was built
            inputs = [sym("x", f.size1_in(0))] + ([sym("p", f.size1_in(1))] if f.n_in() > 1 else [])
            objective, rows = f(*inputs)
            nlp = {"x": inputs[0], "f": objective, "g": rows, **({"p": inputs[1]} if len(inputs) > 1 else {})}
            source = _generate_solver(name, kind.split(" ", 1)[1], nlp, tmp)
        else:
            source = _generate_function(f, name, tmp)
        target = Path(spec["target"])
        built = tmp / target.name
        subprocess.run([spec["compiler"], "-fPIC", "-shared", *spec["flags"], str(source), "-o", str(built)],
                       check=True, capture_output=True, timeout=COMPILE_TIMEOUT)
        os.replace(built, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        lock.unlink(missing_ok=True)


if __name__ == "__main__":
    build_from_spec(json.loads(Path(sys.argv[1]).read_text()))
