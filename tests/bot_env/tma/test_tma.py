"""The onboard TMA filter: measurement model, prior, process model, robustness, consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from bot_env.models.targets import NCVTargetModel
from bot_env.tma import TargetTracker, TMAConfig, measurement_function, process_model
from bot_env.tma.tracker import OUTPUT_NOT_FINITE
from bot_env.validation import ConfigError

DT = 60.0  # s
SIGMA = 0.005  # m/s^2, the targets' acceleration noise in these tests (the tracker's model)


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def carrier_legs(
    headings: list[float], leg_steps: int, speed: float = 5.0
) -> tuple[np.ndarray, np.ndarray]:
    """Carrier positions and velocities (steps + 1, 2) for straight legs at the given headings.

    ``v[k]`` is the velocity held during step k (from k - 1 to k) and at measurement k.
    """
    n = len(headings) * leg_steps
    xy = np.zeros((n + 1, 2))
    v = np.zeros((n + 1, 2))
    for k in range(n + 1):
        h = headings[min(max(k - 1, 0) // leg_steps, len(headings) - 1)]
        v[k] = speed * np.array([math.sin(h), math.cos(h)])
        if k > 0:
            xy[k] = xy[k - 1] + DT * v[k]
    return xy, v


def scenario(
    rng: np.random.Generator, sigma_eps: float, leg_steps: int = 30
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Truth (n + 1, 5), carrier xy and v (n + 1, 2): a target at 6-14 km, one 90 deg turn.

    The first leg is 30-80 deg off the initial bearing. Draws where the target comes within
    3 km of the carrier (a collision course, not a TMA problem) are redrawn.
    """
    while True:
        r0 = rng.uniform(6_000.0, 14_000.0)
        b0 = rng.uniform(-math.pi, math.pi)
        h1 = b0 + rng.choice([-1.0, 1.0]) * math.radians(rng.uniform(30.0, 80.0))
        h2 = h1 + rng.choice([-1.0, 1.0]) * math.radians(90.0)
        cxy, cv = carrier_legs([h1, h2], leg_steps)
        w0 = np.array([r0 * math.sin(b0), rng.normal(0, 3), r0 * math.cos(b0), rng.normal(0, 3)])
        w = NCVTargetModel(DT, sigma_eps).simulate(w0, rng.standard_normal((2 * leg_steps, 2)))
        if np.min(np.hypot(w[:, 0] - cxy[:, 0], w[:, 2] - cxy[:, 1])) > 3_000.0:
            f0 = rng.uniform(100.0, 300.0)
            return np.column_stack([w, np.full(len(w), f0)]), cxy, cv


def noisy_measurement(
    rng: np.random.Generator, cfg: TMAConfig, state: np.ndarray, cxy: np.ndarray, cv: np.ndarray
) -> np.ndarray:
    z = measurement_function(state, cxy, cv, cfg.sound_speed)
    sd = np.array([math.radians(cfg.bearing_std_deg), cfg.frequency_std_hz])
    return z + sd * rng.standard_normal(2)


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------


def test_measurement_model_against_hand_computation():
    carrier_xy, carrier_v = np.array([100.0, 200.0]), np.array([2.0, 0.0])
    target = np.array([3100.0, -4.0, 3200.0, -3.0, 150.0])  # 3 km east and 3 km north
    b, f = measurement_function(target, carrier_xy, carrier_v, sound_speed=1500.0)
    assert b == pytest.approx(math.pi / 4, abs=1e-12)
    # relative velocity (-6, -3) along the unit line of sight (1, 1)/sqrt(2): closing
    rdot = (-6.0 - 3.0) / math.sqrt(2.0)
    assert f == pytest.approx(150.0 * (1.0 + 9.0 / math.sqrt(2.0) / 1500.0), rel=1e-12)
    assert f == pytest.approx(150.0 * (1.0 - rdot / 1500.0), rel=1e-12)
    assert f > 150.0
    # opening (velocities reversed) hears a lower tone; due south is -pi, in [-pi, pi)
    opening = target * np.array([1.0, -1.0, 1.0, -1.0, 1.0])
    assert measurement_function(opening, carrier_xy, -carrier_v)[1] < 150.0
    south = np.array([100.0, 0.0, -800.0, 0.0, 150.0])
    assert measurement_function(south, carrier_xy, carrier_v)[0] == pytest.approx(-math.pi)
    # vectorised over states
    both = measurement_function(np.stack([target, south]), carrier_xy, carrier_v)
    assert both.shape == (2, 2)
    np.testing.assert_allclose(both[0], [b, f])


def test_initialisation_geometry():
    cfg = TMAConfig()
    tracker = TargetTracker(cfg, DT, SIGMA)
    assert not tracker.initialized
    carrier = np.array([1_000.0, -2_000.0])
    b = math.radians(30.0)
    tracker.initialize(carrier, b, 212.5)
    assert tracker.initialized
    m, p = tracker.mean, tracker.cov
    along = np.array([math.sin(b), math.cos(b)])
    np.testing.assert_allclose(m[[0, 2]], carrier + 10_000.0 * along, atol=1e-9)
    np.testing.assert_array_equal(m[[1, 3, 4]], [0.0, 0.0, 212.5])
    w, v = np.linalg.eigh(tracker.position_cov)  # ascending: across, then along
    cross_std = 10_000.0 * math.radians(1.0)
    np.testing.assert_allclose(w, [cross_std**2, 5_000.0**2], rtol=1e-10)
    assert abs(v[:, 1] @ along) == pytest.approx(1.0, abs=1e-12)
    assert abs(v[:, 0] @ along) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(np.diag(p)[[1, 3, 4]], [25.0, 25.0, 4.0])
    p_off = p.copy()
    p_off[np.ix_([0, 2], [0, 2])] = 0.0
    np.testing.assert_array_equal(p_off, np.diag(np.diag(p_off)))


def test_process_model_matches_target_model_and_predict_is_exact():
    cfg = TMAConfig(sigma_eps=0.01, f0_drift_std_hz=1e-3)
    f, q = process_model(cfg, DT)
    target = NCVTargetModel(DT, 0.01)
    np.testing.assert_array_equal(f[:4, :4], target.transition)
    np.testing.assert_allclose(q[:4, :4], target.process_covariance)
    assert f[4, 4] == 1.0 and q[4, 4] == pytest.approx(1e-6)
    assert not f[4, :4].any() and not q[4, :4].any()
    # the unscented transform is exact for a linear model
    tracker = TargetTracker(cfg, DT, SIGMA)
    tracker.initialize([0.0, 0.0], 0.7, 180.0)
    m0, p0 = tracker.mean, tracker.cov
    tracker.predict()
    np.testing.assert_allclose(tracker.mean, f @ m0, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(tracker.cov, f @ p0 @ f.T + q, rtol=1e-8, atol=1e-9)


def test_update_handles_the_bearing_wrap():
    """A target due south, seen across the -pi / pi cut, and the same scene turned by 90 deg.

    Without the circular measurement mean and the wrapped residual, the south case would see
    an innovation of about 2 pi and throw the estimate away; with them the two updates agree
    (to the small non-equivariance of Cholesky sigma points) and a bearing given as b + 2 pi
    is the same measurement as b.
    """
    turn = np.array([[0.0, -1.0], [1.0, 0.0]])  # bearing - 90 deg: south -> east

    def updated(b_init: float, b_meas: float, r: np.ndarray) -> np.ndarray:
        tracker = TargetTracker(TMAConfig(), DT, SIGMA)
        tracker.initialize([0.0, 0.0], b_init, 200.0)
        tracker.predict()
        tracker.update(b_meas, 200.05, r @ [0.0, 180.0], r @ [0.0, 3.0])
        return tracker.mean

    south = updated(math.pi - 1e-3, -math.pi + 2e-3, np.eye(2))
    east = updated(math.pi / 2 - 1e-3, math.pi / 2 + 2e-3, turn)
    np.testing.assert_allclose(turn @ south[[0, 2]], east[[0, 2]], atol=5.0)  # m; cross std 158
    np.testing.assert_allclose(turn @ south[[1, 3]], east[[1, 3]], atol=0.05)  # m/s
    assert south[4] == pytest.approx(east[4], abs=1e-3)
    np.testing.assert_allclose(updated(math.pi - 1e-3, math.pi + 2e-3, np.eye(2)), south)


# --------------------------------------------------------------------------------------------
# consistency in simulation
# --------------------------------------------------------------------------------------------


def test_manoeuvre_observability_nan_free_and_nees():
    """50 seeded runs: a nearly constant-velocity target, one carrier turn after 30 min.

    The frequency is weak (0.5 Hz) so that, as in bearings-only TMA, the range is poorly known
    until the carrier manoeuvres. The truth follows the filter's own motion model, so the
    average NEES over runs at the last step must lie in its chi-square 95% interval.
    """
    sigma = 1e-4
    cfg = TMAConfig(sigma_eps=sigma, frequency_std_hz=0.5)
    runs, legs = 50, 30
    rng = np.random.default_rng(2024)
    err_turn, err_end, nees_end = [], [], []
    for _ in range(runs):
        truth, cxy, cv = scenario(rng, sigma, legs)
        tracker = TargetTracker(cfg, DT, SIGMA)
        for k in range(len(truth)):
            z = noisy_measurement(rng, cfg, truth[k], cxy[k], cv[k])
            tracker.step((z[0], z[1]), cxy[k], cv[k])
            assert np.all(np.isfinite(tracker.mean)) and np.all(np.isfinite(tracker.cov))
            if k == legs:
                err_turn.append(math.hypot(*(tracker.mean - truth[k])[[0, 2]]))
        e = tracker.mean - truth[-1]
        err_end.append(math.hypot(e[0], e[2]))
        nees_end.append(e @ np.linalg.solve(tracker.cov, e))
        assert tracker.repairs == 0
    assert np.median(err_end) < 0.4 * np.median(err_turn)
    lo, hi = chi2.ppf([0.025, 0.975], 5 * runs) / runs
    assert lo < np.mean(nees_end) < hi


# --------------------------------------------------------------------------------------------
# robustness
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kernel", ["filterpy", "numba"])
def test_non_positive_definite_covariance_is_repaired(kernel):
    tracker = TargetTracker(TMAConfig(kernel=kernel), DT, SIGMA)
    tracker.initialize([0.0, 0.0], 0.4, 200.0)
    tracker.step((0.41, 200.1), [0.0, 300.0], [0.0, 5.0])
    assert tracker.repairs == 0 and not tracker.last_step_repaired
    p = tracker.cov
    w, v = np.linalg.eigh(p)
    w[0] = -abs(w[-1]) * 1e-3  # one clearly negative eigenvalue
    bad = (v * w) @ v.T
    tracker.set_state(tracker.mean, bad)
    tracker.step((0.42, 200.1), [0.0, 600.0], [0.0, 5.0])
    assert tracker.repairs == 1 and tracker.last_step_repaired
    assert np.all(np.isfinite(tracker.mean)) and np.all(np.isfinite(tracker.cov))
    assert np.linalg.eigvalsh(tracker.cov).min() > 0.0
    tracker.step((0.43, 200.1), [0.0, 900.0], [0.0, 5.0])
    assert tracker.repairs == 1 and not tracker.last_step_repaired


def test_non_finite_result_restores_the_last_good_state():
    tracker = TargetTracker(TMAConfig(), DT, SIGMA)
    tracker.initialize([0.0, 0.0], 0.4, 200.0)
    good_mean = tracker.mean
    tracker._kernel.predict = lambda x, p: (x * np.nan, p * np.nan, OUTPUT_NOT_FINITE)
    tracker.predict()
    assert tracker.repairs == 1 and tracker.last_step_repaired
    np.testing.assert_array_equal(tracker.mean, good_mean)
    assert np.all(np.isfinite(tracker.cov)) and np.linalg.eigvalsh(tracker.cov).min() > 0.0


def test_step_before_initialisation_and_without_measurement():
    tracker = TargetTracker(TMAConfig(), DT, SIGMA)
    with pytest.raises(RuntimeError):
        _ = tracker.mean
    tracker.step(None, [0.0, 0.0], [0.0, 5.0])
    assert not tracker.initialized
    tracker.step((0.3, 150.0), [0.0, 0.0], [0.0, 5.0])
    assert tracker.initialized
    p0 = tracker.cov
    tracker.step(None, [0.0, 300.0], [0.0, 5.0])  # predict only: uncertainty grows
    assert np.trace(tracker.position_cov) > np.trace(p0[np.ix_([0, 2], [0, 2])])
    with pytest.raises(ValueError, match="finite"):
        tracker.update(float("nan"), 150.0, [0.0, 0.0], [0.0, 5.0])


# --------------------------------------------------------------------------------------------
# the numba kernel
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_numba_kernel_equals_filterpy(seed):
    rng = np.random.default_rng(seed)
    headings = list(rng.uniform(-math.pi, math.pi, 5))  # four manoeuvres
    cxy, cv = carrier_legs(headings, 12)
    cfg = TMAConfig(sigma_eps=float(rng.uniform(1e-3, 1e-2)))
    ref = TargetTracker(cfg, DT, SIGMA)
    fast = TargetTracker(TMAConfig(**{**cfg.to_dict(), "kernel": "numba"}), DT, SIGMA)
    f, _ = process_model(cfg, DT)
    r0, b0 = rng.uniform(5_000, 15_000), rng.uniform(-math.pi, math.pi)
    state = np.array([r0 * math.sin(b0), rng.normal(0, 3), r0 * math.cos(b0), rng.normal(0, 3)])
    state = np.append(state, rng.uniform(100, 300))
    for k in range(len(cxy)):
        z = noisy_measurement(rng, cfg, state, cxy[k], cv[k])
        measurement = None if (k > 0 and rng.random() < 0.15) else (z[0], z[1])  # some gaps
        ref.step(measurement, cxy[k], cv[k])
        fast.step(measurement, cxy[k], cv[k])
        std = np.sqrt(np.diag(ref.cov))
        np.testing.assert_allclose(fast.mean, ref.mean, rtol=1e-8, atol=1e-8 * std.max())
        np.testing.assert_allclose(
            fast.cov / np.outer(std, std), ref.cov / np.outer(std, std), rtol=0, atol=1e-8
        )
        state = f @ state
    assert k >= 50
    assert fast.repairs == ref.repairs


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------


def test_config_defaults_and_round_trip():
    cfg = TMAConfig()
    assert cfg.kernel == "filterpy" and cfg.bearing_std_deg == 1.0
    assert TMAConfig.from_dict(None) == cfg
    assert TMAConfig.from_dict(cfg.to_dict()) == cfg
    assert TMAConfig.from_dict({"alpha": 0.5, "kernel": "numba"}).alpha == 0.5


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ({"bearing_sd": 1.0}, ["scenario.tma", "bearing_sd", "bearing_std_deg"]),
        ({"bearing_std_deg": -1.0}, ["scenario.tma.bearing_std_deg", "-1.0", "> 0"]),
        ({"alpha": 2.0}, ["scenario.tma.alpha", "2.0", "<= 1"]),
        ({"sound_speed": "fast"}, ["scenario.tma.sound_speed", "'fast'", "finite number"]),
        ({"kernel": "cuda"}, ["scenario.tma.kernel", "'cuda'", "numba"]),
        ([1, 2], ["scenario.tma", "mapping"]),
    ],
)
def test_config_errors_name_the_field(spec, words):
    with pytest.raises(ConfigError) as info:
        TMAConfig.from_dict(spec, field="scenario.tma")
    for word in words:
        assert word in str(info.value)


def test_config_constructor_validates():
    with pytest.raises(ConfigError, match=r"tma\.prior_range_m"):
        TMAConfig(prior_range_m=0.0)
    with pytest.raises(ConfigError, match=r"tma\.dt"):
        TargetTracker(TMAConfig(), dt=-1.0, sigma_eps=SIGMA)


def test_process_noise_has_one_source():
    """The filter assumes the target's own sigma_eps unless tma.sigma_eps overrides it."""
    with pytest.raises(ConfigError, match=r"tma\.sigma_eps: not set"):
        TargetTracker(TMAConfig(), DT)  # neither an override nor a target model
    assert TargetTracker(TMAConfig(), DT, 0.002).sigma_eps == 0.002
    assert TargetTracker(TMAConfig(sigma_eps=0.004), DT, 0.002).sigma_eps == 0.004
    _, q = process_model(TMAConfig(), DT, 0.002)
    _, q_override = process_model(TMAConfig(sigma_eps=0.002), DT)
    np.testing.assert_array_equal(q, q_override)
    np.testing.assert_array_equal(q[:4, :4], NCVTargetModel(DT, 0.002).process_covariance)


def test_env_trackers_follow_the_scenario_targets_and_overrides():
    import gymnasium as gym

    import bot_env  # noqa: F401
    from bot_env.scenario import describe_scenario, tma_process_noise

    env = gym.make("bot_env/Scenario3-v0", horizon_steps=2).unwrapped
    env.reset(seed=0)
    sigma = env.scenario.targets[0].model.sigma_eps
    assert [tr.sigma_eps for tr in env._trackers] == [sigma]
    assert tma_process_noise(env.scenario) == [("T1", sigma, False)]
    assert "from the target models" in describe_scenario(env.scenario)
    over = gym.make("bot_env/Scenario3-v0", horizon_steps=2, tma={"sigma_eps": 0.01}).unwrapped
    over.reset(seed=0)
    assert [tr.sigma_eps for tr in over._trackers] == [0.01]
    assert "override: tma.sigma_eps" in describe_scenario(over.scenario)
