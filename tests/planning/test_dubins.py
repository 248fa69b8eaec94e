"""Dubins words (stack.planning.dubins): every word ends on the goal, the vectorised length is the shortest
word, and the closed-form cases (straight ahead, half turn, mirror and reversal symmetry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stack.planning.curve_length import CurveLength
from stack.planning.dubins import DubinsPath, dubins_paths

WORDS = {"LSL", "RSR", "LSR", "RSL", "RLR", "LRL"}


def _random_pairs(n: int, seed: int, spread: float = 12.0):
    """Seeded random (start, goal) pose pairs, a mix of far and close (close ones exercise the CCC words)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        s = spread if i % 2 else 3.0
        a = (*rng.uniform(-s, s, 2), rng.uniform(-math.pi, math.pi))
        b = (*rng.uniform(-s, s, 2), rng.uniform(-math.pi, math.pi))
        out.append((tuple(map(float, a)), tuple(map(float, b))))
    return out


PAIRS = _random_pairs(60, seed=7)
RADII = (1.0, 4.93)  # a unit circle and about the trailer's minimum turning radius


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _integrate(path: DubinsPath, start, ds: float | None = None):
    """End pose of ``path`` from ``start`` by integrating its curvature function.

    The curvature is read from ``path.curvature(s)`` at the middle of each piece of travel; with
    ``ds=None`` the pieces are the three segments (exact for piecewise-constant curvature), otherwise
    fixed steps of ``ds`` integrated as exact arcs (so a wrong switching point shows).
    """
    x, y, th = start
    if ds is None:
        pieces = [seg for seg in path.lengths]
        starts = np.cumsum((0.0,) + path.lengths)[:-1]
    else:
        n = max(1, int(math.ceil(path.length / ds)))
        pieces = [path.length / n] * n
        starts = np.arange(n) * (path.length / n)
    for s0, h in zip(starts, pieces):
        if h <= 0.0:
            continue
        k = path.curvature(s0 + 0.5 * h)
        if k == 0.0:
            x, y = x + h * math.cos(th), y + h * math.sin(th)
        else:
            th1 = th + k * h
            x, y = x + (math.sin(th1) - math.sin(th)) / k, y - (math.cos(th1) - math.cos(th)) / k
            th = th1
    return x, y, th


@pytest.mark.parametrize("radius", RADII)
def test_every_word_ends_on_the_goal_pose(radius):
    seen = set()
    for start, goal in PAIRS:
        paths = dubins_paths(start, goal, radius)
        assert paths, f"no Dubins word from {start} to {goal}"
        for q in paths:
            seen.add(q.kinds)
            assert q.kinds in WORDS and q.radius == radius
            assert all(seg >= 0.0 for seg in q.lengths)
            x, y, th = _integrate(q, start)
            assert math.hypot(x - goal[0], y - goal[1]) < 1e-9 * max(1.0, q.length), (q, start, goal)
            assert abs(_wrap(th - goal[2])) < 1e-9, (q, start, goal)
    # The sample exercises all six words, so none of the six formulas goes untested.
    assert seen == WORDS


def test_curvature_switches_at_segment_boundaries():
    """Stepping the curvature function at 1 cm lands on the goal too (within the step's discretisation).

    A switch inside a step misassigns at most half a step of curvature jump 2/r, so two switches cost at
    most ``ds * 2 / r`` = 0.01 rad of heading. The position error on paths up to 45 m measured 0.041 m;
    the bound 0.06 m keeps a 50 % margin (a switch misplaced by a whole segment is off by metres).
    """
    r, ds = 2.0, 0.01
    for start, goal in PAIRS[:12]:
        for q in dubins_paths(start, goal, r):
            x, y, th = _integrate(q, start, ds=ds)
            assert math.hypot(x - goal[0], y - goal[1]) < 0.06
            assert abs(_wrap(th - goal[2])) <= ds * 2.0 / r + 1e-12
            for i, kind in enumerate(q.kinds):
                if q.lengths[i] > 1e-6:
                    mid = sum(q.lengths[:i]) + 0.5 * q.lengths[i]
                    assert q.curvature(mid) == {"L": 0.5, "S": 0.0, "R": -0.5}[kind]


def test_paths_are_sorted_shortest_first():
    for start, goal in PAIRS:
        lengths = [q.length for q in dubins_paths(start, goal, 3.0)]
        assert lengths == sorted(lengths)


def dubins_length(x, y, yaw, goal, radius):
    """OMPL's Dubins lengths, the search's pose bound (:class:`CurveLength`)."""
    return CurveLength(radius, both_directions=False).lengths(x, y, yaw, goal)


@pytest.mark.parametrize("radius", RADII)
def test_the_pose_bound_s_length_is_our_shortest_word(radius):
    """OMPL's lengths (the heuristic) and our words (the goal connections) are two implementations of one thing."""
    starts = np.array([s for s, _ in PAIRS])
    for _, goal in PAIRS[:10]:
        got = dubins_length(starts[:, 0], starts[:, 1], starts[:, 2], goal, radius)
        want = np.array([dubins_paths(tuple(s), goal, radius)[0].length for s in starts])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert got.shape == (len(starts),)


def test_the_lengths_keep_the_input_shape():
    x = np.zeros((3, 4))
    out = dubins_length(x, x + 1.0, x, (5.0, 0.0, 0.0), 2.0)
    assert out.shape == (3, 4) and np.all(np.isfinite(out))


@pytest.mark.parametrize("d", [0.5, 3.0, 17.0])
@pytest.mark.parametrize("radius", RADII)
def test_straight_ahead_is_the_distance(d, radius):
    for heading in (0.0, 1.0, -2.5):
        start = (1.0, -2.0, heading)
        goal = (1.0 + d * math.cos(heading), -2.0 + d * math.sin(heading), heading)
        best = dubins_paths(start, goal, radius)[0]
        assert best.length == pytest.approx(d, abs=1e-9)
        assert best.lengths[0] == pytest.approx(0.0, abs=1e-9) and best.lengths[2] == pytest.approx(0.0, abs=1e-9)
        got = dubins_length(np.array([start[0]]), np.array([start[1]]), np.array([heading]), goal, radius)
        assert got[0] == pytest.approx(d, abs=1e-9)


def test_a_pose_to_itself_has_zero_length():
    r = 2.5
    for yaw in (0.2, 0.3, 1.0, 2.0, -0.3):
        assert dubins_paths((1.0, 1.0, yaw), (1.0, 1.0, yaw), r)[0].length == pytest.approx(0.0, abs=1e-9), yaw
        got = dubins_length(np.array([1.0]), np.array([1.0]), np.array([yaw]), (1.0, 1.0, yaw), r)
        assert got[0] == pytest.approx(0.0, abs=1e-9), yaw


def test_trivial_and_half_turn_cases():
    r = 2.5
    # Already there with yaw 0 (the base direction the code falls back to): length zero.
    assert dubins_paths((1.0, 1.0, 0.0), (1.0, 1.0, 0.0), r)[0].length == pytest.approx(0.0, abs=1e-9)
    # A half turn to the left onto the parallel lane 2r away: one semicircle.
    half = dubins_paths((0.0, 0.0, 0.0), (0.0, 2 * r, math.pi), r)[0]
    assert half.length == pytest.approx(math.pi * r, abs=1e-9)
    assert half.kinds[0] == "L" or half.kinds[-1] == "L"
    # Facing the wrong way on the spot needs more than a half turn of travel (no turning in place).
    assert dubins_paths((0.0, 0.0, 0.0), (0.0, 0.0, math.pi), r)[0].length > math.pi * r


def test_length_is_at_least_the_distance_and_invariant_to_rigid_motion():
    c, s = math.cos(0.8), math.sin(0.8)

    def move(p):
        return (3.0 + c * p[0] - s * p[1], -1.0 + s * p[0] + c * p[1], p[2] + 0.8)

    for start, goal in PAIRS:
        length = dubins_paths(start, goal, 2.0)[0].length
        assert length >= math.hypot(goal[0] - start[0], goal[1] - start[1]) - 1e-9
        assert dubins_paths(move(start), move(goal), 2.0)[0].length == pytest.approx(length, rel=1e-9, abs=1e-9)


def test_mirror_and_reversal_symmetry():
    """Mirroring (y, yaw -> -y, -yaw) swaps L and R; driving B->A with turned headings retraces A->B."""
    for start, goal in PAIRS:
        length = dubins_paths(start, goal, 2.0)[0].length
        mirrored = dubins_paths((start[0], -start[1], -start[2]), (goal[0], -goal[1], -goal[2]), 2.0)[0]
        assert mirrored.length == pytest.approx(length, rel=1e-9, abs=1e-9)
        back = dubins_paths((goal[0], goal[1], goal[2] + math.pi), (start[0], start[1], start[2] + math.pi), 2.0)[0]
        assert back.length == pytest.approx(length, rel=1e-9, abs=1e-9)
