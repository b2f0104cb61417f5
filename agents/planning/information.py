"""What a carrier path will teach the TMA: its predicted uncertainty (the dual effect).

Bearings from a path that turns and closes carry more range information than bearings from a
straight run. For candidate carrier paths, the filter's covariance along each path is predicted
by the recursion of an extended information filter on the target's mean path:

    P_{k+1|k} = F P_k F^T + Q,   P_{k+1}^{-1} = P_{k+1|k}^{-1} + P_d,k H_k^T R^{-1} H_k

with ``F``, ``Q`` and ``R`` the TMA's own models (:mod:`bot_env.tma.model`), ``H_k`` the
Jacobian of the sensor's measurement function (:func:`bot_env.models.sensor.
measurement_function`, bearing and Doppler frequency) at the predicted target state seen from
the carrier's position and velocity on the path, and ``P_d,k`` the detection probability of the
sonar equation at the loss the path meets (the posterior Cramér-Rao bound recursion along the
mean path; ``PlannerConfig.info_weight``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from agents.base import Info
from bot_env.mission import Mission
from bot_env.models.measurement import measurement_function

if TYPE_CHECKING:
    from bot_env.tma.config import TMAConfig


def measurement_jacobian(
    state: np.ndarray, carrier_xy: np.ndarray, carrier_vxy: np.ndarray, sound_speed: float
) -> np.ndarray:
    """``dh/dx`` (2, 5) of bearing and frequency at a target state (5,), by central differences.

    The step is relative (1e-6 of each component's scale, at least 1e-3 m, m/s or Hz); the
    bearing difference is wrapped so that a step across north does not jump by 2 pi.
    """
    out = np.empty((2, 5))
    for i in range(5):
        h = max(1e-3, 1e-6 * abs(float(state[i])))
        up, down = state.copy(), state.copy()
        up[i] += h
        down[i] -= h
        d = measurement_function(up, carrier_xy, carrier_vxy, sound_speed) - measurement_function(
            down, carrier_xy, carrier_vxy, sound_speed
        )
        d[0] = (d[0] + np.pi) % (2 * np.pi) - np.pi
        out[:, i] = d / (2 * h)
    return out


@dataclass(frozen=True)
class _Recursion:
    """The fixed parts of one track's information recursion (``means``: now and the T steps).

    ``se_offset``: the signal excess (dB) of the target's source level at zero loss.
    """

    f: np.ndarray
    q: np.ndarray
    r_inv: np.ndarray
    means: list[np.ndarray]
    cov0: np.ndarray
    sound_speed: float
    se_offset: float


def _recursion(mission: Mission, tma: TMAConfig, info: Info, target: int, steps: int) -> _Recursion:
    """The recursion's models and the track's mean path over ``steps`` steps."""
    from bot_env.tma.model import measurement_covariance, process_model

    sc = mission.scenario
    f, q = process_model(tma, sc.time_step, sc.targets[target].model.sigma_eps)
    r_inv = np.linalg.inv(measurement_covariance(tma))
    mean0 = np.asarray(info["tma_mean"][target], dtype=float)
    cov0 = np.asarray(info["tma_cov"][target], dtype=float)
    se_offset = float(sc.sonar.equation.signal_excess(sc.targets[target].source_level, 0.0))
    means = [mean0]
    for _ in range(steps):
        means.append(f @ means[-1])
    return _Recursion(f, q, r_inv, means, cov0, tma.sound_speed, se_offset)


def _path_uncertainty(
    mission: Mission, target: int, recursion: _Recursion, start: np.ndarray, path: np.ndarray
) -> float:
    """Mean over the steps of one path (T, 3) from ``start`` of the position's ``log det``."""
    sc = mission.scenario
    equation = sc.sonar.equation
    f, q, r_inv = recursion.f, recursion.q, recursion.r_inv
    steps = path.shape[0]
    p = recursion.cov0.copy()
    prev = start
    total = 0.0
    for k in range(steps):
        pos = path[k]
        vel = (pos[:2] - prev[:2]) / sc.time_step
        prev = pos
        x = recursion.means[k + 1]
        p = f @ p @ f.T + q
        rng = float(np.hypot(x[0] - pos[0], x[2] - pos[1]))
        cw = float(mission.world.cw_fields[target].tl(rng, float(pos[2])))
        if sc.sonar.require_detection:
            pd = float(equation.detection_probability(recursion.se_offset - cw))
        else:
            pd = 1.0
        if pd > 0.0:
            h = measurement_jacobian(x, pos[:2], vel, recursion.sound_speed)
            p = np.linalg.inv(np.linalg.inv(p) + pd * (h.T @ r_inv @ h))
            p = 0.5 * (p + p.T)
        pos_cov = p[np.ix_([0, 2], [0, 2])]
        total += float(np.log(max(np.linalg.det(pos_cov), 1e-300)))
    return total / steps


def predicted_uncertainty(
    mission: Mission, info: Info, paths: np.ndarray, target: int = 0
) -> np.ndarray:
    """Mean over the steps of each path of ``log det`` of the predicted position covariance.

    Parameters
    ----------
    mission : Mission
        The scenario (TMA models, sonar, fields, lattice).
    info : Mapping
        The present decision view (its ``tma_mean`` and ``tma_cov``).
    paths : np.ndarray, shape (A, T, 3)
        Carrier positions (m) after each of the next T steps, for A candidate paths.
    target : int
        Which target's track.

    Returns
    -------
    np.ndarray, shape (A,)
        In log(m^4): lower is better known. Zeros without TMA or before the track starts.
    """
    sc = mission.scenario
    if sc.tma is None or "tma_mean" not in info or not bool(info["tma_initialized"][target]):
        return np.zeros(paths.shape[0])
    recursion = _recursion(mission, sc.tma, info, target, paths.shape[1])
    start = np.asarray(info["carrier_position"], dtype=float)
    out = np.zeros(paths.shape[0])
    for i in range(paths.shape[0]):
        out[i] = _path_uncertainty(mission, target, recursion, start, paths[i])
    return out
