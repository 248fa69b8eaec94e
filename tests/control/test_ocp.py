import dataclasses
import numpy as np
import pytest

import casadi as ca

from stack.control.ocp import build_tracking_ocp
from stack.core.config import ControllerConfig
from stack.core.footprint import car_polygon, disc_cover, trailer_polygon
from stack.core.rig import advance_np
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.optim.blocks import rig_values, stage_model
from stack.optim.exact_clearance import TermCounts
from stack.sim.plant import Plant, PlantState, TickInput


@pytest.fixture
def states():
    rng = np.random.default_rng(4)
    x = rng.uniform([-5, -5, -np.pi, -np.pi], [5, 5, np.pi, np.pi], size=(50, 4))
    x[:, 3] = x[:, 2] - rng.uniform(-0.8, 0.8, 50)
    return x


def test_the_stage_model_is_the_rig_model_integrated_the_same_way(states):
    p = VehicleParams()
    F, rig = stage_model(0.1, 2), rig_values(p)
    for x in states[:10]:
        expected, _ = advance_np(x, 0.1, np.array([-1.2, 0.15]), 0.1, 2, p)
        np.testing.assert_allclose(np.asarray(F(x, 0.1, -1.2, 0.15, 0.0, 1.0, rig)).ravel(), expected, atol=1e-12)
    # Bias adds to the wheel angle and the gain scales the speed.
    expected, _ = advance_np(states[0], 0.1, np.array([-1.0, 0.15]), 0.1, 2, p, speed_gain=1.1, wheel_offset=0.05)
    np.testing.assert_allclose(np.asarray(F(states[0], 0.1, -1.0, 0.15, 0.05, 1.1, rig)).ravel(), expected,
                               atol=1e-12)


def test_the_stage_model_takes_the_lengths_as_inputs_and_compiles_nothing_for_a_new_rig(states):
    """With ``geometry`` the lengths are inputs: one function predicts any rig's lengths exactly."""
    p = VehicleParams()
    F = stage_model(0.1, 2, geometry=True)
    for lengths in ([1.159, 2.693], [0.4, 5.5], [-0.3, 3.0]):
        rig = dataclasses.replace(p, hitch_offset=lengths[0], trailer_wheelbase=lengths[1])
        expected, _ = advance_np(states[1], 0.1, np.array([-1.0, 0.15]), 0.1, 2, rig)
        got = np.asarray(F(states[1], 0.1, -1.0, 0.15, 0.0, 1.0, rig_values(p), lengths)).ravel()
        np.testing.assert_allclose(got, expected, atol=1e-12)


@pytest.mark.parametrize("substeps", [2, 10])
def test_with_every_disturbance_off_the_ocp_predicts_the_plants_next_state_to_1e9(states, substeps):
    """The OCP's first stage, fed what the plant did, satisfies its continuity rows to 1e-9."""
    p = VehicleParams()
    cfg = ControllerConfig(horizon=4, substeps=substeps)
    ocp = build_tracking_ocp(p, cfg)
    g = ca.Function("g", [ocp.w, ocp.p], [ocp.g])
    world = World.build((-100, -100, 100, 100), [], 1.0)
    plant = Plant(p, cfg.dt, substeps, FootprintChecker.build(world, p))
    calm = TickInput(0.0, 1.0, np.zeros(4))
    lay = ocp.layout
    rng = np.random.default_rng(5)
    for x in states[:10]:
        steer, rate, v = rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6), rng.uniform(-1.5, 1.5)
        nxt = plant.step(PlantState(x, steer), np.array([v, steer + cfg.dt * rate]), calm)
        w = np.zeros(lay.n_w)
        w[lay.z[0]] = [*x, steer]
        w[lay.u[0]] = [v, rate]
        w[lay.z[1]] = [*nxt.x, nxt.steer]
        p_vec = ocp.params.pack(x0=x, steer0=steer, bias=0.0, gain=1.0, x_ref=0.0, u_ref=0.0, rig=rig_values(p), dt=cfg.dt,
                                lengths=[p.hitch_offset, p.trailer_wheelbase], plan_lengths=0.0)
        gap = np.asarray(g(w, p_vec)).ravel()[lay.g_dyn[:2]]
        assert np.abs(gap).max() < 1e-9


@pytest.mark.parametrize("n_car,n_trailer", [(1, 1), (4, 3), (6, 5)])
def test_discs_cover_both_body_rectangles(states, n_car, n_trailer):
    p = VehicleParams()
    cover = disc_cover(p, n_car, n_trailer)
    centres = cover.centres(states, p)  # [S, D, 2]
    s, t = np.meshgrid(np.linspace(0, 1, 15), np.linspace(0, 1, 15))
    for polys, idx, r in ((car_polygon(states, p), slice(0, n_car), cover.car_radius),
                          (trailer_polygon(states, p), slice(n_car, None), cover.trailer_radius)):
        a, b, d = polys[:, 0], polys[:, 1], polys[:, 3]
        pts = a[:, None, None] + s[..., None] * (b - a)[:, None, None] + t[..., None] * (d - a)[:, None, None]
        dist = np.linalg.norm(pts.reshape(len(states), -1, 1, 2) - centres[:, None, idx], axis=-1).min(axis=-1)
        assert dist.max() <= r + 1e-9
    # And the radii are not wastefully large: the cover is tight at the slice corners.
    assert cover.car_radius == pytest.approx(np.hypot(p.car_length / n_car / 2, p.width / 2))


def test_layout_indices_are_a_partition():
    p = VehicleParams()
    ocp = build_tracking_ocp(p, ControllerConfig(horizon=8), TermCounts(1, 4))
    lay = ocp.layout
    w_idx = np.concatenate((lay.z.ravel(), lay.u.ravel(), lay.s.ravel()))
    g_idx = np.concatenate((lay.g_dyn.ravel(), lay.g_path.ravel()))
    assert sorted(w_idx) == list(range(lay.n_w)) == list(range(ocp.w.shape[0]))
    assert sorted(g_idx) == list(range(lay.n_g)) == list(range(ocp.g.shape[0]))
    assert ocp.p.shape[0] == ocp.params.size
    assert lay.g_path.shape == (8, 3)


def test_the_config_offers_exactly_the_solver_backends_there_are():
    import dataclasses

    from stack.control import SOLVERS
    from stack.core.config import ControllerConfig

    field = {f.name: f for f in dataclasses.fields(ControllerConfig)}["solver"]
    assert tuple(field.metadata["choices"]) == tuple(SOLVERS)


def test_the_tracker_keeps_the_planners_hitch_bound_where_the_bodies_touch_before_max_hitch():
    from stack.core.footprint import fold_angle, hitch_limit

    p = VehicleParams()
    assert fold_angle(p) < p.max_hitch, "the default rig's bodies touch before max_hitch: the case this guards"
    ocp = build_tracking_ocp(p, ControllerConfig(horizon=5))
    rows = ocp.layout.g_path[:, 0]
    np.testing.assert_allclose(ocp.ubg[rows], hitch_limit(p))
    np.testing.assert_allclose(ocp.lbg[rows], -hitch_limit(p))
    assert hitch_limit(p) < p.max_hitch
