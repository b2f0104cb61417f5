"""``tma.prior_velocity``: the prior velocity from the target law (``auto``) or 0 (``zero``)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from bot_env.models.targets import NCVTargetModel
from bot_env.tma import (
    FilterBank,
    TargetLaw,
    TargetTracker,
    TMAConfig,
    initial_state,
    velocity_prior,
)
from bot_env.tma.priors import range_prior
from bot_env.validation import ConfigError

DT = 60.0  # s
SIGMA = 0.002  # m/s^2
#: a law with position-velocity cross terms at time 0 (x, vx, y, vy)
MEAN0 = np.array([15_000.0, -4.0, 6_000.0, -1.0])
COV0 = np.array(
    [
        [1.0e6, 300.0, 4.0e5, 20.0],
        [300.0, 1.0, 150.0, 0.2],
        [4.0e5, 150.0, 9.0e5, 80.0],
        [20.0, 0.2, 80.0, 1.5],
    ]
)
AUTO = {"prior_range_m": "auto", "prior_range_std_m": "auto", "prior_velocity": "auto"}


def law() -> TargetLaw:
    return TargetLaw(MEAN0.copy(), COV0.copy(), NCVTargetModel(DT, SIGMA), "T1")


def expected_velocity(step: int) -> tuple[np.ndarray, np.ndarray]:
    """The NCV law's velocity moments after ``step`` steps, in closed form: the mean does not
    move and each step adds (sigma T)^2 per axis (``K = (T^2 / 2, T)``, velocity part T)."""
    cov = COV0[np.ix_([1, 3], [1, 3])] + step * (SIGMA * DT) ** 2 * np.eye(2)
    return MEAN0[[1, 3]], cov


@pytest.mark.parametrize("step", [0, 7])
def test_auto_prior_velocity_is_the_law_at_the_track_start(step):
    """mean (vx, vy) and its covariance block are the law's at the track's start (computed in
    closed form here); no position-velocity cross terms; the position and f0 parts are those
    of the zero setting (only the velocity changes); filterpy, numba and the batch agree."""
    carrier = np.array([1_500.0, -300.0])
    bearing, freq = 1.2, 301.0
    cfg = TMAConfig(**AUTO)
    tracker = TargetTracker(cfg, DT, SIGMA, law())
    tracker.initialize(carrier, bearing, freq, step=step)
    m, p = tracker.mean, tracker.cov
    v_mean, v_cov = expected_velocity(step)
    np.testing.assert_array_equal(m[[1, 3]], v_mean)
    np.testing.assert_allclose(p[np.ix_([1, 3], [1, 3])], v_cov, rtol=1e-12)
    assert not p[np.ix_([0, 2, 4], [1, 3])].any()  # uncorrelated with position and f0
    zero = TargetTracker(TMAConfig(**{**AUTO, "prior_velocity": "zero"}), DT, SIGMA, law())
    zero.initialize(carrier, bearing, freq, step=step)
    keep = [0, 2, 4]
    np.testing.assert_array_equal(m[keep], zero.mean[keep])
    np.testing.assert_array_equal(p[np.ix_(keep, keep)], zero.cov[np.ix_(keep, keep)])
    np.testing.assert_array_equal(zero.mean[[1, 3]], [0.0, 0.0])
    np.testing.assert_array_equal(zero.cov[np.ix_([1, 3], [1, 3])], 25.0 * np.eye(2))
    # the public pieces say the same
    vm, vc = velocity_prior(cfg, law(), step)
    np.testing.assert_array_equal(vm, v_mean)
    np.testing.assert_allclose(vc, v_cov, rtol=1e-12)
    r0, sr = range_prior(cfg, law(), step, carrier)
    x, pp = initial_state(cfg, carrier, bearing, freq, r0, sr, (vm, vc))
    np.testing.assert_array_equal(x, m)
    np.testing.assert_array_equal(pp, p)
    # numba and a bank of two build the same prior, bit for bit
    fast = TargetTracker(TMAConfig(**{**AUTO, "kernel": "numba"}), DT, SIGMA, law())
    fast.initialize(carrier, bearing, freq, step=step)
    batch = FilterBank(fast.config, DT, [SIGMA], 2, [law()])
    batch.initialize(
        np.array([1]), carrier[None], np.array([bearing]), np.array([freq]), np.array([step])
    )
    for other in (fast.mean, batch.mean[1, 0]):
        np.testing.assert_array_equal(other, m)
    for other in (fast.cov, batch.cov[1, 0]):
        np.testing.assert_array_equal(other, p)


def test_zero_is_the_default_and_the_old_prior():
    assert TMAConfig().prior_velocity == "zero" and not TMAConfig().auto_velocity
    cfg = TMAConfig(prior_speed_std_mps=3.0)
    x, p = initial_state(cfg, np.zeros(2), 0.5, 200.0)
    np.testing.assert_array_equal(x[[1, 3]], [0.0, 0.0])
    np.testing.assert_array_equal(p[np.ix_([1, 3], [1, 3])], 9.0 * np.eye(2))
    vm, vc = velocity_prior(cfg, None, 12)  # no law needed
    np.testing.assert_array_equal(vm, [0.0, 0.0])
    np.testing.assert_array_equal(vc, 9.0 * np.eye(2))


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("law", ["scenario.tma.prior_velocity", "'law'", "'zero'", "'auto'"]),
        ("Auto", ["scenario.tma.prior_velocity", "'Auto'", "'auto'"]),
        (0.0, ["scenario.tma.prior_velocity", "0.0", "'zero'"]),
    ],
)
def test_a_bad_value_is_refused_with_the_field_named(value, words):
    with pytest.raises(ConfigError) as info:
        TMAConfig.from_dict({"prior_velocity": value}, field="scenario.tma")
    for word in words:
        assert word in str(info.value)
    with pytest.raises(ConfigError, match=r"tma\.prior_velocity"):
        TMAConfig(prior_velocity=value)


def test_auto_needs_a_law_with_a_velocity_spread():
    cfg = TMAConfig(prior_velocity="auto")
    with pytest.raises(ConfigError, match=r"tma\.prior_velocity: got 'auto' but the tracker has"):
        TargetTracker(cfg, DT, SIGMA)
    flat_v = COV0.copy()
    flat_v[np.ix_([1, 3], [0, 1, 2, 3])] = 0.0
    flat_v[np.ix_([0, 1, 2, 3], [1, 3])] = 0.0
    flat = TargetLaw(MEAN0, flat_v, NCVTargetModel(DT, SIGMA), "T9")
    with pytest.raises(ConfigError, match=r"tma\.prior_velocity: got 'auto' but target T9") as e:
        TargetTracker(cfg, DT, SIGMA, flat)
    assert "'zero'" in str(e.value)
    TargetTracker(TMAConfig(), DT, SIGMA, flat)  # zero needs no law spread
    with pytest.raises(ConfigError, match="velocity_prior"):
        initial_state(cfg, np.zeros(2), 0.3, 300.0)
    # at scenario load (scenario 3 sets auto): a law without a velocity spread is refused
    from bot_env.envs.bot_env import BOTEnv
    from bot_env.scenario import read_scenario_dict

    target = dict(read_scenario_dict("scenario3")["targets"][0])
    target["initial_std"] = [1000.0, 0.0, 1000.0, 0.0]
    with pytest.raises(ConfigError, match=r"tma\.prior_velocity: got 'auto' but target T1"):
        BOTEnv("scenario3", targets=[target])
    BOTEnv("scenario3", targets=[target], tma={"prior_velocity": "zero"})  # explicit old prior
    with pytest.raises(ConfigError, match=r"tma\.prior_velocity: got 'fast'"):
        BOTEnv("scenario3", tma={"prior_velocity": "fast"})


def test_scenarios_three_to_five_take_the_velocity_from_the_brief():
    """Scenario 3 sets ``auto`` (4 and 5 inherit it); 1-2 have no TMA (their observation does
    not involve it); in an episode the track's first estimate is the prior, whose velocity is
    the law's at the step of the first detection."""
    from bot_env.envs.bot_env import BOTEnv
    from bot_env.scenario import load_scenario

    for name in ("scenario1", "scenario2"):
        assert load_scenario(name).tma is None
    for name in ("scenario3", "scenario4", "scenario5"):
        assert load_scenario(name).tma.prior_velocity == "auto"
    env = BOTEnv("scenario3", horizon_steps=2)
    env.reset(seed=3)
    h = env.privileged().episode_record()
    t0 = int(np.argmax(np.isfinite(h.tma_mean[:, 0, 0])))
    target = env.scenario.targets[0]
    m, c = target.model.moments(np.asarray(target.initial_mean), np.asarray(target.initial_cov), t0)
    np.testing.assert_array_equal(h.tma_mean[t0, 0][[1, 3]], m[[1, 3]])
    vel = np.ix_([1, 3], [1, 3])
    np.testing.assert_array_equal(h.tma_cov[t0, 0][vel], c[vel])


@pytest.mark.parametrize("setting", ["auto", "zero"])
def test_window_fit_takes_the_velocity_prior(setting):
    """Three bearings far away on a straight leg hold little velocity information: the fit's
    velocity is the prior's mean (the law's with auto, 0 with zero) to well within the prior's
    spread, and the filterpy and numba trackers restart a thrown-off track identically."""
    from bot_env.tma import measurement_function
    from bot_env.tma.recovery import fit_window

    cfg = TMAConfig(prior_velocity=setting, prior_speed_std_mps=0.5)
    truth = np.array([20_000.0, -4.0, 5_000.0, -1.0, 300.0])
    cxy = np.array([[0.0, 0.0], [300.0, 0.0], [600.0, 0.0]])
    cv = np.tile([5.0, 0.0], (3, 1))
    states = [truth - np.array([-4.0 * DT * k, 0.0, -DT * k, 0.0, 0.0]) for k in (2, 1, 0)]
    z = np.array([measurement_function(s, c, v) for s, c, v in zip(states, cxy, cv, strict=True)])
    car = np.column_stack([cxy, cv])
    v_prior = (np.array([-4.0, -1.0]), 0.25 * np.eye(2)) if setting == "auto" else None
    fit = fit_window(cfg, DT, z, car, np.arange(3), (20_600.0, 1_000.0), velocity_prior=v_prior)
    assert fit is not None
    target_v = np.array([-4.0, -1.0]) if setting == "auto" else np.zeros(2)
    assert np.all(np.abs(fit.mean[[1, 3]] - target_v) < 0.25), fit.mean
    assert np.all(np.sqrt(np.diag(fit.cov)[[1, 3]]) <= 0.5 + 1e-9)  # not wider than the prior


def test_restart_prior_uses_the_setting():
    """A track thrown off (set_state) restarts through the window fit with the configured
    velocity prior: filterpy, numba and the batch agree (to rounding, bit for bit)."""
    rng = np.random.default_rng(4)
    from bot_env.tma import measurement_function

    cxy = np.cumsum(np.tile([300.0, 0.0], (30, 1)), axis=0)
    cxy[15:, 1] = np.cumsum(np.full(15, 300.0))
    cv = np.tile([5.0, 0.0], (30, 1))
    cv[15:] = [0.0, 5.0]
    state = np.array([14_000.0, -4.0, 6_000.0, -1.0, 300.0])
    f = np.eye(5)
    f[0, 1] = f[2, 3] = DT
    for setting in ("auto", "zero"):
        cfg = TMAConfig(**{**AUTO, "prior_velocity": setting, "kernel": "filterpy"})
        ref = TargetTracker(cfg, DT, SIGMA, law())
        fast = TargetTracker(TMAConfig(**{**cfg.to_dict(), "kernel": "numba"}), DT, SIGMA, law())
        batch = FilterBank(fast.config, DT, [SIGMA], 1, [law()])
        s = state.copy()
        for k in range(30):
            zk = measurement_function(s, cxy[k], cv[k])
            zk = zk + np.array([math.radians(1.0), 0.05]) * rng.standard_normal(2)
            car = np.array([[*cxy[k], *cv[k]]])
            if k == 0:
                ref.initialize(cxy[k], zk[0], zk[1], 0, cv[k])
                fast.initialize(cxy[k], zk[0], zk[1], 0, cv[k])
                batch.initialize(
                    np.array([0]), cxy[k][None], zk[:1], zk[1:], np.zeros(1), cv[k][None]
                )
            else:
                ref.step((zk[0], zk[1]), cxy[k], cv[k])
                fast.step((zk[0], zk[1]), cxy[k], cv[k])
                batch.step(np.array([0]), np.array([True]), zk[None], car)
            if k == 12:
                wrong = fast.mean + np.array([12_000.0, 0.0, 8_000.0, 0.0, 0.0])
                cov = np.diag([1e4, 0.01, 1e4, 0.01, 1e-4])
                for tr in (ref, fast):
                    tr.set_state(wrong, cov)
                batch.set_state([0], wrong[None], cov[None])
            np.testing.assert_array_equal(batch.mean[0, 0], fast.mean)
            np.testing.assert_array_equal(batch.cov[0, 0], fast.cov)
            std = np.sqrt(np.diag(ref.cov))
            np.testing.assert_allclose(fast.mean, ref.mean, rtol=1e-7, atol=1e-7 * std.max())
            s = f @ s
        assert ref.reinitializations == fast.reinitializations == 1
        assert batch.reinitializations[0, 0] == 1


@pytest.mark.parametrize("setting", ["auto", "zero"])
def test_vector_env_equals_botenvs_for_both_settings(setting):
    """Scenario 3 with each setting: the vector env (batched UKF) equals N BOTEnvs with the
    numba kernel bit for bit (observations hold the TMA estimate), and the filterpy BOTEnv to
    rounding."""
    from bot_env.envs.bot_env import BOTEnv
    from bot_env.envs.vector_env import BOTVectorEnv

    tma = {"prior_velocity": setting}
    seeds = [21, 22]
    venv = BOTVectorEnv("scenario3", num_envs=2, horizon_steps=3, tma=tma)
    refs = [BOTEnv("scenario3", horizon_steps=3, tma=tma) for _ in seeds]
    slow = BOTEnv("scenario3", horizon_steps=3, tma={**tma, "kernel": "filterpy"})
    obs_v, info_v = venv.reset(seed=seeds)
    outs = [r.reset(seed=s) for r, s in zip(refs, seeds, strict=True)]
    obs_s, _ = slow.reset(seed=seeds[0])
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infeasible.*")
        for _ in range(3):
            for i in range(2):
                np.testing.assert_array_equal(obs_v[i], outs[i][0])
            np.testing.assert_allclose(obs_s, obs_v[0], rtol=1e-6, atol=1e-3)
            mask = info_v["action_mask"]
            actions = np.array([rng.choice(np.flatnonzero(mask[i])) for i in range(2)])
            obs_v, _, _, _, info_v = venv.step(actions)
            outs = [(r.step(int(a))[0], None) for r, a in zip(refs, actions, strict=True)]
            obs_s = slow.step(int(actions[0]))[0]
    for i in range(2):
        np.testing.assert_array_equal(obs_v[i], outs[i][0])
    assert refs[0].tma.config.auto_velocity == (setting == "auto")
