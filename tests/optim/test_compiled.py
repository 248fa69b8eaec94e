"""Compiled solvers: built once per problem and reused from disk, equal to the interpreted ones, never failing."""

from __future__ import annotations

import os
import shutil
import time

import casadi as ca
import numpy as np
import pytest

from stack.optim.compiled import COMPILE_TIMEOUT, CodeCache


def _problem(scale: float = 1.0) -> dict:
    """A small parametric NLP: Rosenbrock with a parameter-shifted disc constraint."""
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p", 2)
    f = scale * (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    return {"x": x, "p": p, "f": f, "g": ca.sumsqr(x - p)}


def _solve(solver: ca.Function) -> np.ndarray:
    return np.asarray(solver(x0=[0.0, 0.0], p=[0.2, 0.1], lbg=0.0, ubg=1.0)["x"]).ravel()


OPTS = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}}
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler on this machine")


@needs_cc
def test_a_problem_is_compiled_once_and_later_caches_load_it_with_the_same_solution(tmp_path):
    notices: list[str] = []
    first = CodeCache(tmp_path, notices.append)
    compiled = first.nlpsol("rosen", "ipopt", _problem(), OPTS)
    assert len(notices) == 1 and "compiling rosen" in notices[0]
    libraries = list(tmp_path.glob("rosen-*.so"))
    assert len(libraries) == 1
    later = CodeCache(tmp_path, notices.append)
    assert later.library("rosen", "ipopt", _problem()) == libraries[0]
    assert len(notices) == 1  # loaded, not compiled again
    interpreted = ca.nlpsol("rosen", "ipopt", _problem(), OPTS)
    np.testing.assert_allclose(_solve(later.nlpsol("rosen", "ipopt", _problem(), OPTS)), _solve(interpreted),
                               atol=1e-8)
    np.testing.assert_allclose(_solve(compiled), _solve(interpreted), atol=1e-8)


@needs_cc
def test_a_different_problem_gets_a_library_of_its_own(tmp_path):
    cache = CodeCache(tmp_path)
    assert cache.library("rosen", "ipopt", _problem(1.0)) != cache.library("rosen", "ipopt", _problem(2.0))


@pytest.mark.parametrize("compiler, says", [("no-such-compiler-here", "no C compiler"), ("false", "failed")])
def test_without_a_working_compiler_it_falls_back_to_interpreted_functions_with_one_notice(tmp_path, compiler, says):
    notices: list[str] = []
    cache = CodeCache(tmp_path, notices.append, compiler=compiler)
    solvers = [cache.nlpsol("rosen", "ipopt", _problem(), OPTS) for _ in range(2)]
    fallback = [n for n in notices if "interpreted" in n]
    assert len(fallback) == 1 and says in fallback[0]
    interpreted = ca.nlpsol("rosen", "ipopt", _problem(), OPTS)
    for s in solvers:
        np.testing.assert_allclose(_solve(s), _solve(interpreted), atol=1e-8)
    assert not list(tmp_path.glob("*.so"))


def test_no_directory_keeps_every_solver_interpreted(tmp_path, monkeypatch):
    monkeypatch.setenv("STACK_NO_COMPILE", "1")
    cache = CodeCache.default()
    assert cache.directory is None and cache.library("rosen", "ipopt", _problem()) is None
    monkeypatch.delenv("STACK_NO_COMPILE")
    monkeypatch.setenv("STACK_CACHE_DIR", str(tmp_path))
    assert CodeCache.default().directory.parent == tmp_path


@needs_cc
def test_a_function_is_compiled_once_and_evaluates_as_the_interpreted_one(tmp_path):
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p")
    f = ca.Function("shape", [x, p], [ca.sin(x) * p, ca.sumsqr(x)])
    notices: list[str] = []
    compiled = CodeCache(tmp_path, notices.append).function("shape", f)
    again = CodeCache(tmp_path, notices.append).function("shape", f)
    assert len(notices) == 1 and len(list(tmp_path.glob("shape-*.so"))) == 1
    for g in (compiled, again):
        for a, b in zip(g([0.1, 0.2, 0.3], 2.0), f([0.1, 0.2, 0.3], 2.0)):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-14)


def test_without_a_compiler_a_function_stays_interpreted(tmp_path):
    x = ca.SX.sym("x")
    f = ca.Function("sq", [x], [x * x])
    notices: list[str] = []
    assert CodeCache(tmp_path, notices.append, compiler="no-such-compiler-here").function("sq", f) is f
    assert len(notices) == 1 and "no C compiler" in notices[0]


@needs_cc
def test_a_library_that_will_not_load_falls_back_with_one_notice(tmp_path):
    CodeCache(tmp_path).nlpsol("rosen", "ipopt", _problem(), OPTS)
    (library,) = tmp_path.glob("rosen-*.so")
    library.write_bytes(b"not a shared library")
    notices: list[str] = []
    cache = CodeCache(tmp_path, notices.append)
    solver = cache.nlpsol("rosen", "ipopt", _problem(), OPTS)
    assert len(notices) == 1 and "loading" in notices[0] and "interpreted" in notices[0]
    np.testing.assert_allclose(_solve(solver), _solve(ca.nlpsol("rosen", "ipopt", _problem(), OPTS)), atol=1e-8)
    cache.nlpsol("rosen", "ipopt", _problem(), OPTS)
    assert len(notices) == 1  # not tried again by the same cache


@needs_cc
def test_another_solver_plugin_gets_a_library_of_its_own(tmp_path):
    cache = CodeCache(tmp_path)
    assert cache.library("rosen", "ipopt", _problem()) != cache.library("rosen", "sqpmethod", _problem())


def test_in_the_background_a_missing_library_is_compiled_behind_an_interpreted_call(tmp_path):
    import time

    x = ca.SX.sym("x")
    f = ca.Function("sq", [x], [x ** 2 + 1])
    notices = []
    first = CodeCache(tmp_path, notices.append, background=True)
    assert first.function("sq", f) is f  # interpreted now: nothing waits for the compiler
    assert len(notices) == 1 and "in the background" in notices[0]
    assert first.function("sq", f) is f and len(notices) == 1  # asked again, it neither waits nor says it twice
    deadline = time.monotonic() + 120.0
    while list(tmp_path.glob("*.building")) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert list(tmp_path.glob("*.so")) and not list(tmp_path.glob("building-*"))  # in place, the sources gone
    later = CodeCache(tmp_path, notices.append, background=True).function("sq", f)
    assert later is not f and float(later(3.0)) == 10.0 and len(notices) == 1  # loaded, no compile


@needs_cc
def test_in_the_background_a_solver_runs_interpreted_now_and_compiled_for_the_next_cache(tmp_path):
    import time

    notices: list[str] = []
    now = CodeCache(tmp_path, notices.append, background=True).nlpsol("rosen", "ipopt", _problem(), OPTS)
    assert len(notices) == 1 and "in the background" in notices[0]
    deadline = time.monotonic() + 120.0
    while list(tmp_path.glob("*.building")) and time.monotonic() < deadline:
        time.sleep(0.2)
    libraries = list(tmp_path.glob("rosen-*.so"))
    assert len(libraries) == 1 and not list(tmp_path.glob("building-*"))
    later = CodeCache(tmp_path, notices.append, background=True)
    assert later.library("rosen", "ipopt", _problem()) == libraries[0] and len(notices) == 1
    np.testing.assert_allclose(_solve(later.nlpsol("rosen", "ipopt", _problem(), OPTS)), _solve(now), atol=1e-8)


def test_waiting_for_the_background_ends_when_no_compile_is_under_way(tmp_path):
    cache = CodeCache(tmp_path)
    assert cache.wait_for_background(timeout=0.0)
    lock = tmp_path / "tracker-0123.building"
    lock.write_text("1")
    assert not cache.wait_for_background(timeout=0.3, poll=0.05)
    stale = time.time() - COMPILE_TIMEOUT - 1.0  # a compile that died long ago holds nothing up
    os.utime(lock, (stale, stale))
    assert cache.wait_for_background(timeout=0.3, poll=0.05)
