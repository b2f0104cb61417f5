"""The onboard TMA filter: measurement model, prior, process model, robustness, consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from bot_env.models.targets import NCVTargetModel
from bot_env.tma import (
    TargetLaw,
    TargetTracker,
    TMAConfig,
    initial_state,
    measurement_function,
    process_model,
)
from bot_env.tma.priors import range_prior
from bot_env.tma.ukf_kernel import OUTPUT_NOT_FINITE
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
    sb, r0, sr = math.radians(1.0), 10_000.0, 5_000.0
    lam = math.exp(-0.5 * sb**2)
    np.testing.assert_allclose(m[[0, 2]], carrier + lam * r0 * along, atol=1e-9)
    np.testing.assert_array_equal(m[[1, 3, 4]], [0.0, 0.0, 212.5])
    w, v = np.linalg.eigh(p[np.ix_([0, 2], [0, 2])])  # ascending: across, then along
    # to first order: across (r0^2 + sr^2) sb^2 (the range spread widens it), along sr^2
    np.testing.assert_allclose(w, [(r0**2 + sr**2) * sb**2, sr**2], rtol=1e-3)  # sb^2 = 3e-4
    assert w[0] > (r0 * sb) ** 2 * 1.2  # r0 sb alone (the old prior) was too narrow
    assert abs(v[:, 1] @ along) == pytest.approx(1.0, abs=1e-12)
    assert abs(v[:, 0] @ along) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(np.diag(p)[[1, 3, 4]], [25.0, 25.0, 4.0])
    p_off = p.copy()
    p_off[np.ix_([0, 2], [0, 2])] = 0.0
    np.testing.assert_array_equal(p_off, np.diag(np.diag(p_off)))


@pytest.mark.parametrize(
    ("r0", "sr", "sb_deg"), [(16_000.0, 1_000.0, 1.0), (10_000.0, 5_000.0, 3.0)]
)
def test_prior_is_the_polar_to_cartesian_moments(r0, sr, sb_deg):
    """The prior's position mean and covariance against a Monte Carlo of c + r (sin b, cos b)
    with r ~ N(r0, sr^2) and b ~ N(b0, sb^2): equal to the sampling error (the formulas are
    exact, not first order)."""
    rng = np.random.default_rng(11)
    n = 2_000_000
    c, b0, sb = np.array([300.0, -200.0]), math.radians(68.0), math.radians(sb_deg)
    r = r0 + sr * rng.standard_normal(n)
    b = b0 + sb * rng.standard_normal(n)
    pts = c + r[:, None] * np.column_stack([np.sin(b), np.cos(b)])
    cfg = TMAConfig(bearing_std_deg=sb_deg)
    x, p = initial_state(cfg, c, b0, 300.0, r0, sr)
    mc_mean, mc_cov = pts.mean(axis=0), np.cov(pts.T)
    cov = p[np.ix_([0, 2], [0, 2])]
    # standard errors: sqrt(diag / n) for the mean, about sqrt(2 / n) relative for variances
    np.testing.assert_allclose(x[[0, 2]], mc_mean, atol=4 * math.sqrt(cov.max() / n))
    np.testing.assert_allclose(np.linalg.eigvalsh(cov), np.linalg.eigvalsh(mc_cov), rtol=5e-3)
    np.testing.assert_allclose(cov, mc_cov, atol=5e-3 * math.sqrt(cov[0, 0] * cov[1, 1]))


def test_auto_prior_takes_the_target_law_at_the_track_start():
    """prior_range_m: auto: the range from the carrier to the law's mean, carried to the
    step the track starts, and the law's spread along the line of sight."""
    target = NCVTargetModel(DT, 0.001)
    law = TargetLaw(
        mean=np.array([15_000.0, -4.0, 6_000.0, -1.0]),
        cov=np.diag([1e6, 1.0, 1e6, 1.0]),
        model=target,
    )
    cfg = TMAConfig(prior_range_m="auto", prior_range_std_m="auto")
    r0, sr = range_prior(cfg, law, 0, np.zeros(2))
    assert r0 == pytest.approx(math.hypot(15_000.0, 6_000.0), rel=1e-12)
    assert sr == pytest.approx(1_000.0, rel=1e-12)  # isotropic 1 km law
    # five minutes later, from a carrier that moved east: the law moved west-south-west and
    # spread (1 m/s of velocity spread for 300 s)
    carrier = np.array([1_500.0, 0.0])
    r5, s5 = range_prior(cfg, law, 5, carrier)
    mean5 = np.array([15_000.0 - 4.0 * 300.0, 6_000.0 - 1.0 * 300.0])
    assert r5 == pytest.approx(float(np.hypot(*(mean5 - carrier))), rel=1e-12)
    assert s5 == pytest.approx(math.sqrt(1e6 + 300.0**2), rel=1e-3)
    # a number for the spread is an override
    cfg_std = TMAConfig(prior_range_m="auto", prior_range_std_m=3_000.0)
    assert range_prior(cfg_std, law, 0, np.zeros(2)) == (pytest.approx(r0), 3_000.0)
    # the tracker resolves it at initialize(step=...)
    tracker = TargetTracker(cfg, DT, SIGMA, law)
    tracker.initialize(carrier, math.atan2(*(mean5 - carrier)), 300.0, step=5)
    expected = initial_state(cfg, carrier, math.atan2(*(mean5 - carrier)), 300.0, r5, s5)
    np.testing.assert_array_equal(tracker.mean, expected[0])
    np.testing.assert_array_equal(tracker.cov, expected[1])
    assert tracker.bank.step_index[0] == 5


def test_scenario3_uses_the_auto_prior():
    import gymnasium as gym

    import bot_env  # noqa: F401

    env = gym.make("bot_env/Scenario3-v0", horizon_steps=2).unwrapped
    assert env.scenario.tma.prior_range_m == "auto" == env.scenario.tma.prior_range_std_m
    _, info = env.reset(seed=0)
    bank = env.tma
    assert bank.laws[0] is not None and bank.laws[0].name == "T1"
    assert 900.0 < bank.prior_range_std[0] < 1_200.0  # about the law's 1 km


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ({"prior_range_m": "far"}, ["scenario.tma.prior_range_m", "'far'", "'auto'"]),
        ({"prior_range_std_m": "Auto"}, ["scenario.tma.prior_range_std_m", "'Auto'", "'auto'"]),
        (
            {"prior_range_std_m": "auto"},
            ["scenario.tma.prior_range_std_m", "'auto'", "only with prior_range_m: auto"],
        ),
        (
            {"prior_range_m": 9000.0, "prior_range_std_m": "auto"},
            ["scenario.tma.prior_range_std_m", "prior_range_m: 9000"],
        ),
        ({"prior_range_m": -5.0}, ["scenario.tma.prior_range_m", "-5.0", "> 0"]),
        ({"nis_window": 2.5}, ["scenario.tma.nis_window", "2.5", "integer"]),
        ({"nis_false_alarm": 1.0}, ["scenario.tma.nis_false_alarm", "1.0", "< 1"]),
        ({"reinit_window": 2}, ["scenario.tma.reinit_window", "2", ">= 3"]),
        ({"reinit_inflation": 0.5}, ["scenario.tma.reinit_inflation", "0.5", ">= 1"]),
    ],
)
def test_auto_prior_and_divergence_config_errors(spec, words):
    with pytest.raises(ConfigError) as info:
        TMAConfig.from_dict(spec, field="scenario.tma")
    for word in words:
        assert word in str(info.value)


def test_auto_prior_needs_a_law_with_a_spread():
    cfg = TMAConfig(prior_range_m="auto", prior_range_std_m="auto")
    with pytest.raises(ConfigError, match=r"tma\.prior_range_m: got 'auto' but the tracker has no"):
        TargetTracker(cfg, DT, SIGMA)
    flat = TargetLaw(
        np.array([1e4, 0.0, 0.0, 0.0]), np.zeros((4, 4)), NCVTargetModel(DT, 0.0), "T9"
    )
    with pytest.raises(ConfigError, match=r"prior_range_std_m: got 'auto' but target T9"):
        TargetTracker(cfg, DT, SIGMA, flat)
    # a number for the spread needs no spread in the law
    TargetTracker(TMAConfig(prior_range_m="auto"), DT, SIGMA, flat)
    with pytest.raises(ConfigError, match="range_m"):
        initial_state(cfg, np.zeros(2), 0.3, 300.0)
    with pytest.raises(ConfigError, match=r"tma\.prior_range_m: got '12 km'"):
        from bot_env.envs.bot_env import BOTEnv

        BOTEnv("scenario3", tma={"prior_range_m": "12 km"})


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
    assert tracker.repairs == 0
    p = tracker.cov
    w, v = np.linalg.eigh(p)
    w[0] = -abs(w[-1]) * 1e-3  # one clearly negative eigenvalue
    bad = (v * w) @ v.T
    tracker.set_state(tracker.mean, bad)
    tracker.step((0.42, 200.1), [0.0, 600.0], [0.0, 5.0])
    assert tracker.repairs == 1  # this step was repaired
    assert np.all(np.isfinite(tracker.mean)) and np.all(np.isfinite(tracker.cov))
    assert np.linalg.eigvalsh(tracker.cov).min() > 0.0
    tracker.step((0.43, 200.1), [0.0, 900.0], [0.0, 5.0])
    assert tracker.repairs == 1  # the next one was not


def test_non_finite_result_restores_the_last_good_state():
    tracker = TargetTracker(TMAConfig(), DT, SIGMA)
    tracker.initialize([0.0, 0.0], 0.4, 200.0)
    good_mean = tracker.mean
    tracker.bank.kernel.predict_rows = lambda x, p, rows, q: (  # type: ignore[method-assign]
        x[rows] * np.nan,
        p[rows] * np.nan,
        np.array([OUTPUT_NOT_FINITE]),
    )
    tracker.predict()
    assert tracker.repairs == 1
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
    xy = np.ix_([0, 2], [0, 2])
    assert np.trace(tracker.cov[xy]) > np.trace(p0[xy])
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
    cfg = TMAConfig(sigma_eps=float(rng.uniform(1e-3, 1e-2)), kernel="filterpy")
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
    assert cfg.kernel == "numba" and cfg.bearing_std_deg == 1.0
    assert TMAConfig.from_dict(None) == cfg
    assert TMAConfig.from_dict(cfg.to_dict()) == cfg
    assert TMAConfig.from_dict({"alpha": 0.5, "kernel": "filterpy"}).alpha == 0.5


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
    assert TargetTracker(TMAConfig(), DT, 0.002).bank.sigma_eps == [0.002]
    assert TargetTracker(TMAConfig(sigma_eps=0.004), DT, 0.002).bank.sigma_eps == [0.004]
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
    assert env.tma.sigma_eps == [sigma]
    assert tma_process_noise(env.scenario) == [("T1", sigma, False)]
    assert "from the target models" in describe_scenario(env.scenario)
    over = gym.make("bot_env/Scenario3-v0", horizon_steps=2, tma={"sigma_eps": 0.01}).unwrapped
    over.reset(seed=0)
    assert over.tma.sigma_eps == [0.01]
    assert "override: tma.sigma_eps" in describe_scenario(over.scenario)


# --------------------------------------------------------------------------------------------
# divergence: the NIS window test and the re-initialisation
# --------------------------------------------------------------------------------------------


def _run(tracker, rng, cfg, truth, cxy, cv, steps):
    for k in steps:
        z = noisy_measurement(rng, cfg, truth[k], cxy[k], cv[k])
        tracker.step((z[0], z[1]), cxy[k], cv[k])


@pytest.mark.parametrize("kernel", ["filterpy", "numba"])
def test_diverged_track_is_detected_and_restarted(kernel):
    """A consistent track put 15 km off with a 100 m covariance (set_state): the NIS window
    fires once its W updates are in, the track restarts from a fit of the latest measurements
    close to the truth; with nis_window 0 nothing fires and the error stays."""
    rng = np.random.default_rng(5)
    cfg = TMAConfig(sigma_eps=SIGMA, kernel=kernel)
    truth, cxy, cv = scenario(rng, SIGMA, 30)
    runs = {}
    for window in (4, 0):
        tracker = TargetTracker(TMAConfig(**{**cfg.to_dict(), "nis_window": window}), DT, SIGMA)
        rng = np.random.default_rng(6)
        _run(tracker, rng, cfg, truth, cxy, cv, range(40))
        assert tracker.reinitializations == 0  # ordinary filtering: no alarm
        wrong = tracker.mean + np.array([15_000.0, 0.0, -5_000.0, 0.0, 0.0])
        tracker.set_state(wrong, np.diag([1e4, 0.01, 1e4, 0.01, 1e-4]))
        fired_at = []
        for k in range(40, len(truth)):
            before = tracker.reinitializations
            _run(tracker, rng, cfg, truth, cxy, cv, [k])
            if tracker.reinitializations > before:
                fired_at.append(k)
        runs[window] = tracker, fired_at
    tracker, fired_at = runs[4]
    assert fired_at == [43]  # the fourth update after set_state fills the window
    assert tracker.reinitializations == 1 and tracker.repairs == 0
    e = tracker.mean - truth[-1]
    assert math.hypot(e[0], e[2]) < 1_000.0
    assert e[:4] @ np.linalg.solve(tracker.cov[:4, :4], e[:4]) < chi2.ppf(0.999, 4)
    off, fired_off = runs[0]
    assert fired_off == [] and off.reinitializations == 0
    e_off = off.mean - truth[-1]
    assert math.hypot(e_off[0], e_off[2]) > 5_000.0
    assert math.isinf(off.bank.nis_threshold)
    assert tracker.bank.nis_threshold == pytest.approx(chi2.isf(1e-8, 8))


def test_kernels_report_the_same_nis():
    """The NIS each kernel reports: filterpy's and numba's to rounding (the divergence test
    of the bank sees one number, whichever kernel computed it)."""
    rng = np.random.default_rng(9)
    cfg = TMAConfig(sigma_eps=SIGMA, kernel="filterpy")
    truth, cxy, cv = scenario(rng, SIGMA, 20)
    ref = TargetTracker(cfg, DT, SIGMA)
    fast = TargetTracker(TMAConfig(**{**cfg.to_dict(), "kernel": "numba"}), DT, SIGMA)
    assert math.isnan(ref.bank.last_nis[0]) and math.isnan(fast.bank.last_nis[0])
    seen = []
    for k in range(len(truth)):
        z = noisy_measurement(rng, cfg, truth[k], cxy[k], cv[k])
        ref.step((z[0], z[1]), cxy[k], cv[k])
        fast.step((z[0], z[1]), cxy[k], cv[k])
        if k:
            assert fast.bank.last_nis[0] == pytest.approx(ref.bank.last_nis[0], rel=1e-7, abs=1e-9)
            seen.append(fast.bank.last_nis[0])
    assert 1.0 < np.mean(seen) < 3.5  # about 2 (two measurements) for a consistent filter


def test_a_bank_restarts_tracks_as_one_filter_banks_do():
    """The bank's vectorised NIS window and re-initialisation for 3 filters at once:
    bit-identical to 3 one-filter banks (TargetTracker), counts included."""
    from bot_env.tma import FilterBank

    cfg = TMAConfig(sigma_eps=SIGMA, kernel="numba")
    rng = np.random.default_rng(12)
    runs = [scenario(rng, SIGMA, 25) for _ in range(3)]
    batch = FilterBank(cfg, DT, [SIGMA], 3)
    refs = [TargetTracker(cfg, DT, SIGMA) for _ in range(3)]
    rows = np.arange(3)
    for k in range(50):
        zs, car = np.empty((3, 2)), np.empty((3, 4))
        for i, (truth, cxy, cv) in enumerate(runs):
            zs[i] = noisy_measurement(rng, cfg, truth[k], cxy[k], cv[k])
            car[i] = [*cxy[k], *cv[k]]
        measured = rng.random(3) > 0.1
        if k == 0:
            batch.initialize(rows, car[:, :2], zs[:, 0], zs[:, 1], np.zeros(3), car[:, 2:])
            for i in range(3):
                refs[i].initialize(car[i, :2], zs[i, 0], zs[i, 1], 0, car[i, 2:])
        else:
            batch.step(rows, measured, zs, car)
            for i in range(3):
                refs[i].step(tuple(zs[i]) if measured[i] else None, car[i, :2], car[i, 2:])
        if k == 30:  # filters 0 and 2 thrown off
            for i in (0, 2):
                wrong = refs[i].mean + np.array([12_000.0, 0.0, 8_000.0, 0.0, 0.0])
                cov = np.diag([1e4, 0.01, 1e4, 0.01, 1e-4])
                refs[i].set_state(wrong, cov)
                batch.set_state([i], wrong[None], cov[None])
        for i in range(3):
            np.testing.assert_array_equal(batch.mean[i, 0], refs[i].mean)
            np.testing.assert_array_equal(batch.cov[i, 0], refs[i].cov)
            assert batch.reinitializations[i, 0] == refs[i].reinitializations
    assert batch.reinitializations[:, 0].tolist() == [1, 0, 1]
    batch.reset(np.array([0, 1, 2]))
    assert not batch.reinitializations.any()


def test_window_fit_recovers_the_state():
    """Noise-free bearings and frequencies over 8 steps of a turning carrier near the target:
    the fit finds its state to well within its (inflated) standard deviation, from starts
    along the latest bearing and a wrong prior range (10 +- 5 km for a target at 2-5 km); far
    away on a straight leg, where the window holds little range information, the prior range
    wins (a fresh track at the latest bearing)."""
    from bot_env.tma.recovery import fit_window

    cfg = TMAConfig()
    truth0 = np.array([3_000.0, -3.0, 4_000.0, 1.0, 300.0])
    f, _ = process_model(cfg, DT, 0.0)
    cxy, cv = carrier_legs([math.radians(90.0), math.radians(0.0)], 4)
    states = [truth0]
    for _ in range(8):
        states.append(f @ states[-1])
    z = np.array([measurement_function(s, c, v) for s, c, v in zip(states, cxy, cv, strict=True)])
    car = np.column_stack([cxy, cv])
    fit = fit_window(cfg, DT, z, car, np.arange(9), (10_000.0, 5_000.0))
    assert fit is not None and fit.dof == 2 * 9 + 4 - 5
    err = fit.mean - states[-1]
    std = np.sqrt(np.diag(fit.cov))
    assert np.all(np.abs(err) < std), (err, std)
    assert math.hypot(err[0], err[2]) < 200.0  # the wrong prior range pulls ~100 m
    assert fit.chi2 < 0.1  # the measurements are met (the priors pull a little)
    assert fit_window(cfg, DT, z[:2], car[:2], np.arange(2), (1e4, 5e3)) is None  # too few
    # 60 km away, a straight leg of 3 min: the range is the prior's
    far = np.array([0.0, -2.0, 60_000.0, 0.0, 300.0])
    cxy, cv = carrier_legs([math.radians(90.0)], 3)
    states = [far]
    for _ in range(3):
        states.append(f @ states[-1])
    z = np.array([measurement_function(s, c, v) for s, c, v in zip(states, cxy, cv, strict=True)])
    fit = fit_window(cfg, DT, z, np.column_stack([cxy, cv]), np.arange(4), (20_000.0, 5_000.0))
    assert fit is not None
    rng = math.hypot(fit.mean[0] - cxy[-1, 0], fit.mean[2] - cxy[-1, 1])
    assert abs(rng - 20_000.0) < 5_000.0  # nearer the prior's 20 km than the true 60 km
