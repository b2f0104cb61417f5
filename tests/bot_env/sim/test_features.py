"""The observation option ``observation_features="planner"`` (bot_env/sim/features.py).

The features are checked against an independent computation (numpy's Cholesky, the motion
model's matrices, ``World.pair_costs`` and ``ActionLattice.nearest_feasible``); the option must
leave every other output of the env (observation entries, rewards, infos, its random stream)
unchanged bit for bit. The vector env's equality with N BOTEnvs with the option on is in
``test_vector_env.py`` (``test_equals_independent_botenvs_with_planner_features``).
"""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.utils.passive_env_checker import check_obs

import bot_env
from bot_env.envs.bot_env import BOTEnv
from bot_env.envs.vector_env import BOTVectorEnv
from bot_env.sim.features import (
    PLANNER_DRAWS,
    PLANNER_HIGH,
    PLANNER_LOW,
    PlannerFeatures,
    psd_cholesky,
)
from bot_env.sim.observation import observation_space
from bot_env.validation import ConfigError

IDS = sorted(bot_env.SCENARIO_IDS)
INFEASIBLE_WARNING = r"BOTEnv: action \d+ .* is infeasible"
PLANNER = {"observation_features": "planner"}


def base_dim(env: BOTEnv) -> int:
    return 4 + 9 * env.n_targets


def episode(env, seed, actions_seed=0, p_any=0.2):
    """(obs, reward, terminated, info) of every step of one episode, random actions (some
    infeasible), the actions depending only on ``actions_seed`` and the mask."""
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, info)]
    rng = np.random.default_rng(actions_seed)
    done = False
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)
        while not done:
            mask = info["action_mask"]
            if rng.random() < p_any:
                a = int(rng.integers(mask.size))
            else:
                a = int(rng.choice(np.flatnonzero(mask)))
            obs, r, done, _, info = env.step(a)
            out.append((obs, r, done, info))
    return out


def assert_same(a, b, path="info"):
    if isinstance(a, dict):
        assert list(a) == list(b), path
        for key in a:
            assert_same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype, path
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


def independent_costs(env: BOTEnv, info) -> np.ndarray:
    """The expected next-step cost (dB, (A,)) of each action, computed apart from the env's
    kernels: numpy's Cholesky of the belief (zero for a known state), F and K sigma_eps of the
    motion model, the move the lattice applies, ``World.pair_costs`` and numpy's mean."""
    feats: PlannerFeatures = env.sim.features
    mission = env.mission
    t = int(info["time_index"])
    mean, cov, known = info["belief_mean"], info["belief_cov"], info["belief_known"]
    xy = np.empty((PLANNER_DRAWS, env.n_targets, 2))
    for q, model in enumerate(mission.target_models):
        if known[q]:
            m, c = mean[q], cov[q]
        else:  # the prior law carried to time t
            tgt = env.scenario.targets[q]
            m, c = model.moments(tgt.initial_mean, tgt.initial_cov, t)
        root = np.zeros((4, 4)) if not c.any() else np.linalg.cholesky(c)
        w0 = m + feats.z0[:, q, :] @ root.T
        w1 = w0 @ model.transition.T + feats.eps[:, q, :] @ (model.noise_gain * model.sigma_eps).T
        xy[:, q] = w1[:, [0, 2]]
    mask = info["action_mask"]
    applied = [env.lattice.nearest_feasible(a, mask) for a in range(env.lattice.n_actions)]
    positions = (
        info["carrier_position"] + mission.nominal_displacement(t) + env.lattice.offsets[applied]
    )
    return env.world.pair_costs(positions, xy).mean(axis=1)


# ------------------------------------------------------------------------ the default is kept


@pytest.mark.parametrize("scenario", ["scenario1", "scenario3"])
def test_the_option_changes_nothing_else(scenario):
    """Same seed, same actions: the first 4 + 9 K entries, rewards, flags and every info key
    are those of an env without the option (and of ``observation_features=None``), bit for
    bit, and the env's generator ends in the same state."""
    plain = BOTEnv(scenario)
    none = BOTEnv(scenario, observation_features=None)
    planner = BOTEnv(scenario, **PLANNER)
    d = base_dim(plain)
    a, b, c = (episode(e, seed=21) for e in (plain, none, planner))
    assert len(a) == len(b) == len(c) == plain.scenario.horizon_steps + 1
    for (oa, ra, ta, ia), (ob, rb, tb, ib), (oc, rc, tc, ic) in zip(a, b, c, strict=True):
        np.testing.assert_array_equal(ob, oa)
        assert oa.shape == (d,) and oc.shape == (d + plain.lattice.n_actions,)
        np.testing.assert_array_equal(oc[:d], oa)
        assert ra == rb == rc and ta == tb == tc
        assert_same(ia, ib)
        assert_same(ia, ic)
    state = plain.np_random.bit_generator.state
    assert planner.np_random.bit_generator.state == state
    assert plain.observation_space == none.observation_space


# ------------------------------------------------------------------------ what the features are


@pytest.mark.parametrize("scenario", ["scenario1", "scenario3"])
def test_features_equal_an_independent_computation(scenario):
    env = BOTEnv(scenario, **PLANNER)
    d = base_dim(env)
    steps = episode(env, seed=4)
    for obs, _, _, info in steps[:4] + steps[-2:]:
        expected = independent_costs(env, info)
        got = env.sim.features.expected_costs(
            info["carrier_position"][None],
            np.array([info["time_index"]]),
            info["action_mask"][None],
            info["belief_mean"][None],
            info["belief_cov"][None],
            info["belief_known"][None],
        )[0]
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
        np.testing.assert_array_equal(obs[d:], (got / 100.0).astype(np.float32))
        np.testing.assert_allclose(obs[d:], expected / 100.0, rtol=1e-6)
        assert 0.3 < obs[d:].min() and obs[d:].max() < 2.0  # tens of dB, scaled by 1/100


def test_a_known_state_gives_the_greedy_law_exactly():
    """Scenario 1: the state is known, so the draws are the one-step prediction of the state
    with the target's process noise only (L = 0): F w + K sigma_eps eps."""
    env = BOTEnv("scenario1", **PLANNER)
    _, info = env.reset(seed=0)
    feats = env.sim.features
    xy = feats.next_xy(
        np.array([0]), info["belief_mean"][None], info["belief_cov"][None], np.array([[True]])
    )[0]
    model = env.mission.target_models[0]
    w = info["belief_mean"][0]
    pred = model.transition @ w
    expected = pred[[0, 2]] + feats.eps[:, 0, :] @ (model.noise_gain * model.sigma_eps)[[0, 2]].T
    np.testing.assert_allclose(xy[:, 0, :], expected, rtol=1e-13, atol=1e-9)


def test_the_draws_have_the_belief_law():
    """Many draws through the kernel: mean F m and covariance F P F^T + Q of the next
    position (the law the greedy agent samples from), for a correlated 2-target belief."""
    env = BOTEnv("scenario2")
    feats = PlannerFeatures(env.mission, n_draws=200_000)
    rng = np.random.default_rng(3)
    mean = rng.normal(0.0, 1000.0, (2, 4))
    a = rng.normal(size=(2, 4, 4)) * np.array([300.0, 1.0, 300.0, 1.0])[:, None]
    cov = a @ a.transpose(0, 2, 1) + np.eye(4)
    xy = feats.next_xy(np.array([0]), mean[None], cov[None], np.array([[True, True]]))[0]
    for q, model in enumerate(env.mission.target_models):
        m1, c1 = model.moments(mean[q], cov[q], 1)
        sel = [0, 2]
        c_pos = c1[np.ix_(sel, sel)]
        sd = np.sqrt(np.diag(c_pos))
        assert (np.abs(xy[:, q].mean(axis=0) - m1[sel]) < 5 * sd / np.sqrt(2e5)).all()
        np.testing.assert_allclose(np.cov(xy[:, q].T), c_pos, rtol=0.02, atol=0.02 * sd.max() ** 2)


def test_psd_cholesky_is_numpys_and_handles_a_zero_covariance():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = rng.normal(size=(4, 4)) * rng.uniform(0.1, 1e3, 4)
        c = a @ a.T + 1e-6 * np.eye(4)
        np.testing.assert_allclose(psd_cholesky(c), np.linalg.cholesky(c), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(psd_cholesky(np.zeros((4, 4))), np.zeros((4, 4)))
    c = np.diag([4.0, 0.0, 9.0, 0.0])  # semi-definite: zero columns where there is no spread
    np.testing.assert_array_equal(psd_cholesky(c), np.diag([2.0, 0.0, 3.0, 0.0]))


def test_before_a_track_the_features_use_the_prior_law():
    """A sonar that never detects: the TMA never has a track, and the features come from the
    target's prior law carried to the present time (NCVTargetModel.moments)."""
    deaf = {"noise_level": 130.0, "detection_threshold": 60.0}  # figure of merit -40 dB
    env = BOTEnv("scenario3", sonar=deaf, horizon_steps=3, **PLANNER)
    d = base_dim(env)
    for obs, _, _, info in episode(env, seed=2):
        assert not info["belief_known"].any()
        np.testing.assert_allclose(obs[d:], independent_costs(env, info) / 100.0, rtol=1e-6)
    law = env.scenario.targets[0]
    m, c = env.mission.target_models[0].moments(law.initial_mean, law.initial_cov, 7)
    np.testing.assert_allclose(env.sim.features.prior_mean[7, 0], m, rtol=1e-14)
    np.testing.assert_allclose(env.sim.features.prior_cov[7, 0], c, rtol=1e-14)


def test_an_infeasible_move_has_the_cost_of_the_move_applied():
    """Scenario 1 driven to its maximum depth: the deeper moves are masked and their features
    are those of the move the env applies instead (the nearest feasible one)."""
    env = BOTEnv("scenario1", **PLANNER)
    d = base_dim(env)
    deepest = env.lattice.n_actions - 1
    obs, info = env.reset(seed=0)
    seen = 0
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)
        for _ in range(10):
            obs, _, _, _, info = env.step(deepest)
            mask = info["action_mask"]
            for a in np.flatnonzero(~mask).tolist():
                applied = env.lattice.nearest_feasible(a, mask)
                assert obs[d + a] == obs[d + applied]
                seen += 1
            np.testing.assert_allclose(obs[d:], independent_costs(env, info) / 100.0, rtol=1e-6)
    assert seen >= 10


def test_applied_actions_equal_the_lattice_rule():
    env = BOTEnv("scenario3")
    feats = PlannerFeatures(env.mission)
    rng = np.random.default_rng(1)
    a_n = env.lattice.n_actions
    masks = rng.random((300, a_n)) < rng.uniform(0.05, 1.0, (300, 1))
    masks[masks.sum(axis=1) == 0, 7] = True
    masks[:5] = True
    got = feats.applied_actions(masks)
    for i, mask in enumerate(masks):
        assert got[i].tolist() == [env.lattice.nearest_feasible(a, mask) for a in range(a_n)]


# ------------------------------------------------------------------------ surface and checkers


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_with_the_option(env_id):
    env = gym.make(env_id, **PLANNER)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)  # as in test_env.py
        gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_passes_with_the_option(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, **PLANNER)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)  # as in test_env.py
        sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("scenario", ["scenario1", "scenario3"])
def test_the_space_grows_by_n_actions_and_holds_every_observation(scenario):
    env = BOTEnv(scenario, **PLANNER)
    d, a_n = base_dim(env), env.lattice.n_actions
    space = env.observation_space
    assert space.shape == (d + a_n,) and space.dtype == np.float32
    assert space == observation_space(env.n_targets, "planner", a_n)
    plain = observation_space(env.n_targets)
    np.testing.assert_array_equal(space.low[:d], plain.low)
    np.testing.assert_array_equal(space.high[:d], plain.high)
    assert (space.low[d:] == PLANNER_LOW).all() and (space.high[d:] == PLANNER_HIGH).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no clipping warning: the features stay in bounds
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)
        for obs, _, _, _ in episode(env, seed=9):
            check_obs(obs, space, "step")
            assert space.contains(obs)


def test_make_and_make_vec_accept_the_option():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=2, **PLANNER)
    venv = gym.make_vec(
        "bot_env/Scenario3-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        horizon_steps=2,
        **PLANNER,
    )
    assert isinstance(venv, BOTVectorEnv) and venv.observation_features == "planner"
    assert venv.single_observation_space == env.observation_space
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, env.observation_space.shape[0])
    assert venv.observation_space.contains(obs)
    venv.close()


@pytest.mark.parametrize("value", ["plan", "Planner", "", True, 1, ["planner"]])
def test_a_bad_option_is_a_one_line_error_naming_the_field(value):
    for build in (
        lambda: BOTEnv("scenario1", observation_features=value),
        lambda: gym.make("bot_env/Scenario1-v0", observation_features=value),
        lambda: BOTVectorEnv("scenario1", num_envs=2, observation_features=value),
    ):
        with pytest.raises(ConfigError) as err:
            build()
        message = str(err.value)
        assert "\n" not in message
        assert message.startswith("observation_features: got ")
        assert "allowed: None or 'planner'" in message


# ------------------------------------------------------------------------ determinism


def test_same_seed_same_features_and_fixed_draws():
    """The draws are fixed per scenario (not the episode's generator): two envs, or one env
    reset twice with the same seed, or a pickled copy, give the same features."""
    a, b = BOTEnv("scenario3", **PLANNER), BOTEnv("scenario3", **PLANNER)
    np.testing.assert_array_equal(a.sim.features.z0, b.sim.features.z0)
    np.testing.assert_array_equal(a.sim.features.eps, b.sim.features.eps)
    ea, eb = episode(a, seed=5), episode(b, seed=5)
    again = episode(a, seed=5)
    for (oa, *_), (ob, *_), (oc, *_) in zip(ea, eb, again, strict=True):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(oa, oc)
    other = BOTEnv("scenario1", **PLANNER)
    assert not np.array_equal(other.sim.features.z0[:, 0], a.sim.features.z0[:, 0])  # per scenario
    a.reset(seed=8)
    for act in (a.lattice.zero_action, 0):
        a.step(act)
    data = pickle.dumps(a)
    # no TL field: the smallest field alone is 4x the whole pickle (the state, the bank, the
    # lattice's distance tables are in it)
    assert len(data) < 0.25 * min(f.values.nbytes for f in a.world.cw_fields)
    twin = pickle.loads(data)
    for act in (1, a.lattice.zero_action, 2):
        ra, rb = a.step(act), twin.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]


def test_fields_that_do_not_pack_give_the_same_features():
    """Without the packed fields (fields on different grids, or no reciprocity) the features
    come from ``World.pair_costs``'s numpy path, row by row: the same to rounding."""
    env = BOTEnv("scenario3", **PLANNER)
    _, info = env.reset(seed=3)
    args = (
        info["carrier_position"][None],
        np.array([info["time_index"]]),
        info["action_mask"][None],
        info["belief_mean"][None],
        info["belief_cov"][None],
        info["belief_known"][None],
    )
    packed = env.sim.features.expected_costs(*args)
    env.world._packed = None  # what World.packed_fields caches when the fields do not pack
    unpacked = env.sim.features.expected_costs(*args)
    np.testing.assert_allclose(unpacked, packed, rtol=1e-9)
