"""The predicted TMA uncertainty along carrier paths (the belief-aware planner option)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import bot_env  # noqa: F401
from agents.base import as_mission
from agents.planning.information import measurement_jacobian, predicted_uncertainty
from bot_env.envs.decision_view import decision_view


def test_the_bearing_jacobian_is_the_analytic_one():
    state = np.array([3000.0, -4.0, 4000.0, 1.0, 300.0])
    carrier_xy, carrier_v = np.array([100.0, -200.0]), np.array([5.0, 0.0])
    h = measurement_jacobian(state, carrier_xy, carrier_v, 1500.0)
    dx, dy = state[0] - carrier_xy[0], state[2] - carrier_xy[1]
    r2 = dx * dx + dy * dy
    np.testing.assert_allclose(h[0], [dy / r2, 0.0, -dx / r2, 0.0, 0.0], rtol=1e-5, atol=1e-12)
    # frequency f0 (1 - rdot / c): d/df0 = 1 - rdot / c
    rdot = (dx * (state[1] - carrier_v[0]) + dy * (state[3] - carrier_v[1])) / np.sqrt(r2)
    np.testing.assert_allclose(h[1, 4], 1.0 - rdot / 1500.0, rtol=1e-6)


def test_measurements_shrink_the_predicted_uncertainty(monkeypatch):
    """Heard on every step, the position is known better than never heard."""
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=6)
    _, info = env.reset(seed=3)
    view = decision_view(info)
    assert view["tma_initialized"][0]  # the prefix started the track
    mission = as_mission(env)
    nominal = mission.nominal_offsets(int(view["time_index"]), 6)
    path = (view["carrier_position"] + nominal[1:])[None]  # (1, 6, 3): the nominal course
    heard = predicted_uncertainty(mission, view, path)[0]
    field = mission.world.cw_fields[0]
    monkeypatch.setattr(type(field), "tl", lambda self, r, z: np.float64(300.0))  # never detected
    deaf = predicted_uncertainty(mission, view, path)[0]
    assert np.isfinite(heard) and np.isfinite(deaf)
    assert heard < deaf
