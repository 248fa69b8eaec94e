import numpy as np

from stack.control import OpenLoopReplay
from stack.control.demo import reverse_s_curve
from stack.core.vehicle import VehicleParams


def test_replay_applies_the_plan_inputs_in_time_and_ignores_the_measurement():
    p = VehicleParams()
    ref = reverse_s_curve(p, duration=5.0)
    replay = OpenLoopReplay(ref)
    for k in (0, 7, 23, 49):
        out = replay.step(ref.t[k], np.full(4, np.nan))
        np.testing.assert_array_equal(out.u, ref.u[k])
        assert not out.diagnostics.failed
    # Mid-period the held input applies; after the end the rig stops.
    np.testing.assert_array_equal(replay.step(ref.t[12] + 0.05, ref.x[12]).u, ref.u[12])
    assert replay.step(ref.duration + 1.0, ref.x[-1]).u[0] == 0.0
    assert np.any(ref.u[:-1, 1] != ref.u[0, 1]), "the reference must vary for this test to mean anything"
