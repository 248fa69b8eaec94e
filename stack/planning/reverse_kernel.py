"""The search's inner loop in one call: a node's reverse primitives rolled out as one CasADi function.

:func:`stack.planning.primitives.reverse_rollout` steps all primitives of a node together in numpy, but each
sample is still a dozen small array operations, and the profile of the search on the bench grids put more
than half its time there (Python overhead on arrays of seven). This kernel is the same rollout, written once
over the CasADi math namespace from the same model functions (eqs. 9-10 at every sample, the front steer
clipped to its limit and held over the sample, the one rig model's RK4), mapped over the primitives and
evaluated by CasADi's virtual machine in one call per node.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from stack.core.inverse import rear_speed_for_trailer_speed, steer_for_virtual
from stack.core.kinematics import casadi_math
from stack.core.rig import hold_vector
from stack.core.vehicle import VehicleParams
from stack.planning.primitives import STEER_TOLERANCE, Rollout


@dataclass(frozen=True, slots=True)
class ReverseKernel:
    """Reverse primitives at one trailer speed, period and length, for a fixed number of primitives."""

    function: ca.Function
    """``(x0[4], delta_t[1, P]) -> (x[4, P (S + 1)], u[2, P S], steer_peak[1, P])``."""
    count: int
    """Primitives per call P."""
    steps: int
    """Samples per primitive S."""
    max_steer: float
    """The front steer limit [rad]."""

    @staticmethod
    def build(p: VehicleParams, speed: float, dt: float, steps: int, count: int) -> "ReverseKernel":
        """The kernel of ``count`` primitives of ``steps`` samples at trailer speed ``-speed``."""
        m = casadi_math()
        x0, delta_t = ca.SX.sym("x0", 4), ca.SX.sym("delta_t")
        x, xs, us, peak = x0, [x0], [], ca.SX(0.0)
        for _ in range(steps):
            hitch = x[2] - x[3]
            v_r = rear_speed_for_trailer_speed(-speed, hitch, delta_t, m)
            steer = steer_for_virtual(hitch, delta_t, p, m)
            peak = ca.fmax(peak, ca.fabs(steer))
            steer = m.clip(steer, -p.max_steer, p.max_steer)
            x = hold_vector(x, v_r, steer, dt, p, m)
            xs.append(x)
            us.append(ca.vertcat(v_r, steer))
        one = ca.Function("reverse_primitive", [x0, delta_t], [ca.horzcat(*xs), ca.horzcat(*us), peak])
        return ReverseKernel(one.map(count), count, steps, p.max_steer)

    def __call__(self, x0: np.ndarray, delta_t: np.ndarray) -> Rollout:
        """The rollout of ``delta_t[P]`` from ``x0``, as :func:`~stack.planning.primitives.reverse_rollout`
        returns it."""
        n, s = self.count, self.steps
        if len(delta_t) != n:
            raise ValueError(f"this kernel rolls out {n} primitives, not {len(delta_t)}")
        xs, us, peak = self.function(x0, delta_t[None, :])
        # Mapped outputs are the primitives' blocks side by side: column j (S + 1) + k is primitive j, sample k.
        x = np.asarray(xs).reshape(4, n, s + 1).transpose(1, 2, 0)
        u = np.asarray(us).reshape(2, n, s).transpose(1, 2, 0)
        feasible = np.asarray(peak).ravel() <= self.max_steer + STEER_TOLERANCE
        return Rollout(x, u, np.asarray(delta_t, dtype=float), np.full(n, -1, dtype=np.int8), feasible)
