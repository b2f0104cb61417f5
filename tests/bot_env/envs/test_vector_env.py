"""BOTVectorEnv: Gymnasium's vector layer over the simulation core, and its surface.

Episode i of the vector env is ``BOTEnv.reset(seed=s_i)``'s by construction (both are the
simulator; each episode is computed apart from the others). The central test says so once for
every scenario: it runs N BOTEnvs by hand with Gymnasium's NEXT_STEP autoreset (an env that
terminated is reset, without a seed, at the next step, with reward 0) and collects their infos
with ``VectorEnv._add_info``, exactly as ``SyncVectorEnv`` does; the vector env's observations,
rewards, flags and infos (every key, dtype, shape, the ``_key`` masks and the key order) must be
equal to them, bit for bit. The rest is the vector layer: seeds, partial resets, autoreset,
spaces, warnings and errors.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.utils.passive_env_checker import check_obs
from gymnasium.vector import AutoresetMode, VectorEnv

import bot_env
from bot_env.envs.bot_env import BOTEnv
from bot_env.envs.vector_env import BOTVectorEnv
from bot_env.validation import ConfigError

IDS = sorted(bot_env.SCENARIO_IDS)
SCENARIOS = [bot_env.SCENARIO_IDS[i] for i in IDS]
INFEASIBLE = r"(BOTEnv|BOTVectorEnv): action \d+ .* is infeasible"


# --------------------------------------------------------------------------------------------
# the reference: N BOTEnvs with NEXT_STEP autoreset, infos vectorized as SyncVectorEnv does
# --------------------------------------------------------------------------------------------


class _Infos(VectorEnv):
    """Only for ``VectorEnv._add_info``: Gymnasium's own vectorization of per-env infos."""

    def __init__(self, n: int) -> None:
        self.num_envs = n


class Reference:
    """N independent BOTEnvs stepped as SyncVectorEnv (NEXT_STEP autoreset) steps them."""

    def __init__(self, scenario, n, **overrides):
        self.envs = [BOTEnv(scenario, **overrides) for _ in range(n)]
        self.n = n
        self.autoreset = np.zeros(n, dtype=bool)
        self.obs = [None] * n

    def reset(self, seed=None, mask=None):
        seeds = [seed + i for i in range(self.n)] if isinstance(seed, int) else seed
        seeds = seeds or [None] * self.n
        infos: dict = {}
        agg = _Infos(self.n)
        for i, env in enumerate(self.envs):
            if mask is None or mask[i]:
                self.obs[i], info = env.reset(seed=seeds[i])
                self.autoreset[i] = False
                infos = agg._add_info(infos, info, i)
        return np.stack(self.obs), infos

    def step(self, actions):
        agg = _Infos(self.n)
        infos: dict = {}
        rewards = np.zeros(self.n)
        term = np.zeros(self.n, dtype=bool)
        trunc = np.zeros(self.n, dtype=bool)
        # SyncVectorEnv adds the infos in env order; when a reset env (requested_action None)
        # follows a stepped one (an int) it raises. The vector env documents object arrays
        # then: adding the reset envs' infos first gives exactly that, and is SyncVectorEnv's
        # result whenever all envs step or all reset.
        order = sorted(range(self.n), key=lambda i: not self.autoreset[i])
        for i in order:
            env = self.envs[i]
            if self.autoreset[i]:
                self.obs[i], info = env.reset()
            else:
                self.obs[i], rewards[i], term[i], trunc[i], info = env.step(actions[i])
            infos = agg._add_info(infos, info, i)
        self.autoreset = term | trunc
        return np.stack(self.obs), rewards, term, trunc, infos


def assert_same(expected, got, path="info"):
    """Equal structure (keys in order), dtypes, shapes and values, bit for bit."""
    if isinstance(expected, dict):
        assert isinstance(got, dict), path
        assert list(got) == list(expected), f"{path}: keys {list(got)} != {list(expected)}"
        for key in expected:
            assert_same(expected[key], got[key], f"{path}[{key!r}]")
        return
    assert isinstance(got, np.ndarray), f"{path}: {type(got)}"
    assert got.dtype == expected.dtype, f"{path}: dtype {got.dtype} != {expected.dtype}"
    assert got.shape == expected.shape, f"{path}: shape {got.shape} != {expected.shape}"
    np.testing.assert_array_equal(got, expected, err_msg=path)


def assert_step_equal(expected, got):
    names = ("obs", "reward", "terminated", "truncated")
    for e, g, name in zip(expected[:4], got[:4], names, strict=True):
        assert g.dtype == e.dtype, name
        np.testing.assert_array_equal(g, e, err_msg=name)
    assert_same(expected[4], got[4])


def random_actions(rng, mask, p_any=0.15):
    """A feasible action per env, except with probability ``p_any`` any action."""
    n, a = mask.shape
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        if rng.random() < p_any:
            out[i] = rng.integers(a)
        else:
            out[i] = rng.choice(np.flatnonzero(mask[i]))
    return out


def run_both(scenario, n, seed, episodes=2, actions_seed=0, **overrides):
    """Step the vector env and the reference through ``episodes`` episode ends, then the
    autoreset step and one step of the next episode; compare every step. Returns the
    vector env and the number of steps."""
    venv = BOTVectorEnv(scenario, num_envs=n, **overrides)
    ref = Reference(scenario, n, **overrides)
    obs_r, info_r = ref.reset(seed=seed)
    obs_v, info_v = venv.reset(seed=seed)
    np.testing.assert_array_equal(obs_v, obs_r)
    assert_same(info_r, info_v)
    rng = np.random.default_rng(actions_seed)
    ends = steps = after = 0
    mask = info_v["action_mask"]
    while after < 2:
        actions = random_actions(rng, mask)
        expected = ref.step(actions)
        got = venv.step(actions)
        assert_step_equal(expected, got)
        mask = got[4]["action_mask"]
        ends += int(got[2].any())
        after += int(ends >= episodes and not got[2].any())
        steps += 1
    return venv, steps


# --------------------------------------------------------------------------------------------
# the central requirement: equality with N BOTEnvs
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_equals_independent_botenvs(scenario):
    """N = 4, random feasible (and some infeasible) actions, through two episode ends and into
    the third episode, so that autoresets (which continue each env's generator) are covered."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=INFEASIBLE)
        venv, steps = run_both(scenario, 4, seed=100, episodes=2)
    horizon = venv.scenario.horizon_steps
    assert steps > 2 * horizon + 1  # two full episodes, the autoreset step, then more


@pytest.mark.parametrize("scenario", ["scenario1", "scenario3", "scenario4"])
def test_equals_independent_botenvs_with_planner_features(scenario):
    """The same comparison with ``observation_features="planner"`` (bot_env/sim/features.py):
    the vector env's features, computed for all envs in one batch, are BOTEnv's."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=INFEASIBLE)
        venv, steps = run_both(scenario, 4, seed=100, episodes=2, observation_features="planner")
    assert venv.single_observation_space.shape == (4 + 9 * venv.n_targets + venv.lattice.n_actions,)
    assert steps > 2 * venv.scenario.horizon_steps + 1


@pytest.mark.parametrize(
    "overrides",
    [
        {"state_source": "true", "horizon_steps": 3},  # the TMA runs, the agent sees the truth
        {"sonar": {"se_sigma_db": 6.0}, "horizon_steps": 3},  # random detections (the draws)
    ],
)
def test_equals_independent_botenvs_other_configurations(overrides):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=INFEASIBLE)
        run_both("scenario3", 3, seed=5, episodes=1, **overrides)


def test_equals_sync_vector_env_through_make_vec():
    """The registered vector entry point against Gymnasium's own SyncVectorEnv of BOTEnvs."""
    kw = {"horizon_steps": 4}
    sync = gym.make_vec("bot_env/Scenario4-v0", num_envs=3, vectorization_mode="sync", **kw)
    vec = gym.make_vec(
        "bot_env/Scenario4-v0", num_envs=3, vectorization_mode="vector_entry_point", **kw
    )
    assert isinstance(vec, BOTVectorEnv) and vec.spec.id == "bot_env/Scenario4-v0"
    o1, i1 = sync.reset(seed=3)
    o2, i2 = vec.reset(seed=3)
    np.testing.assert_array_equal(o2, o1)
    assert_same(i1, i2)
    rng = np.random.default_rng(1)
    for _ in range(11):  # two episodes of 4 steps, their autoresets, and one more
        actions = random_actions(rng, i2["action_mask"], p_any=0.0)
        a, b = sync.step(actions), vec.step(actions)
        assert_step_equal(a, b)
        i2 = b[4]
    sync.close()
    vec.close()


@pytest.mark.parametrize("features", [None, "planner"])
def test_seed_lists_partial_resets_and_mixed_autoresets(features):
    """``reset(seed=[s, None, ...])``, ``reset(options={"reset_mask": m})`` (only those envs,
    their generators continued) and then steps where some envs autoreset while the others
    step: the reset envs' ``requested_action`` is None among the others' ints (object array).
    With the planner features too (features of a subset of the envs' rows)."""
    n = 3
    kw = {"horizon_steps": 3, "observation_features": features}
    venv = BOTVectorEnv("scenario1", num_envs=n, **kw)
    ref = Reference("scenario1", n, **kw)
    for seeds in ([5, 6, 7], [8, None, 9]):
        exp, got = ref.reset(seed=seeds), venv.reset(seed=seeds)
        np.testing.assert_array_equal(got[0], exp[0])
        assert_same(exp[1], got[1])
    rng = np.random.default_rng(4)
    mask = got[1]["action_mask"]
    mixed = False
    for step in range(12):
        if step == 1:  # env 1 restarts: from now on it is one step behind the others
            m = np.array([False, True, False])
            exp, got = ref.reset(mask=m), venv.reset(options={"reset_mask": m})
            np.testing.assert_array_equal(got[0], exp[0])
            assert_same(exp[1], got[1])
            assert got[1]["_time_index"].tolist() == [False, True, False]
            mask = venv.action_masks()
        actions = random_actions(rng, mask, p_any=0.0)
        exp, got = ref.step(actions), venv.step(actions)
        assert_step_equal(exp, got)
        mask = got[4]["action_mask"]
        requested = got[4]["requested_action"].tolist()
        mixed |= None in requested and any(r is not None for r in requested)
    assert mixed


# --------------------------------------------------------------------------------------------
# determinism, autoreset, the Gymnasium surface
# --------------------------------------------------------------------------------------------


def _rollout(venv, seed, steps):
    out = [venv.reset(seed=seed)]
    rng = np.random.default_rng(9)
    for _ in range(steps):
        out.append(venv.step(random_actions(rng, venv.action_masks(), p_any=0.0)))
    return out


def test_same_seeds_same_arrays():
    a = BOTVectorEnv("scenario3", num_envs=3, horizon_steps=4)
    b = BOTVectorEnv("scenario3", num_envs=3, horizon_steps=4)
    ra, rb = _rollout(a, 21, 10), _rollout(b, 21, 10)
    assert data_equivalence(ra, rb, exact=True)
    assert data_equivalence(_rollout(a, 21, 10), ra, exact=True)  # the same env, reset again
    assert not np.array_equal(_rollout(a, 22, 0)[0][0], ra[0][0])


def test_autoreset_is_next_step():
    venv = BOTVectorEnv("scenario1", num_envs=2, horizon_steps=2)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.autoreset_mode == AutoresetMode.NEXT_STEP
    single = BOTEnv("scenario1", horizon_steps=2)
    obs, info = venv.reset(seed=[4, 5])
    single.reset(seed=4)
    zero = single.lattice.zero_action
    for _ in range(2):
        obs, r, term, trunc, info = venv.step(np.array([zero, zero]))
        single.step(zero)
    assert term.all() and not trunc.any()
    assert (info["steps_remaining"] == 0).all() and info["action_mask"].all()
    obs, r, term, trunc, info = venv.step(np.array([0, 4]))  # the actions are ignored
    first, first_info = single.reset()  # no seed: the generator goes on
    np.testing.assert_array_equal(obs[0], first)
    assert (r == 0).all() and not term.any() and not trunc.any()
    assert info["requested_action"].tolist() == [None, None]
    assert (info["time_index"] == 0).all() and (info["steps_remaining"] == 2).all()
    np.testing.assert_array_equal(info["carrier_position"][0], first_info["carrier_position"])
    obs, r, term, trunc, info = venv.step(np.array([0, 4]))  # now they are applied
    assert info["requested_action"].tolist() == [0, 4] and (r < 0).all()


def test_gymnasium_surface():
    """env_checker-style sanity for a vector env (Gymnasium has no vector env checker)."""
    venv = gym.make_vec("bot_env/Scenario2-v0", num_envs=5, vectorization_mode="vector_entry_point")
    assert isinstance(venv, BOTVectorEnv) and isinstance(venv, VectorEnv)
    ref = BOTEnv("scenario2")
    assert venv.single_observation_space == ref.observation_space
    assert venv.single_action_space == ref.action_space
    assert venv.observation_space.shape == (5, *ref.observation_space.shape)
    assert venv.action_space == gym.spaces.MultiDiscrete([ref.action_space.n] * 5)
    obs, info = venv.reset(seed=0)
    assert isinstance(info, dict) and obs.dtype == np.float32
    assert venv.observation_space.contains(obs)
    for row in obs:
        check_obs(row, venv.single_observation_space, "reset")
    venv.action_space.seed(0)
    first = venv.step(venv.action_space.sample())
    kept = first[0].copy()
    second = venv.step(venv.action_space.sample())
    np.testing.assert_array_equal(first[0], kept)  # returned data is not reused
    obs, rewards, term, trunc, info = second
    assert venv.observation_space.contains(obs)
    assert rewards.dtype == np.float64 and rewards.shape == (5,)
    assert term.dtype == trunc.dtype == np.bool_ and term.shape == trunc.shape == (5,)
    assert info["action_mask"].shape == (5, ref.action_space.n)
    np.testing.assert_array_equal(venv.action_masks(), info["action_mask"])
    assert [m.tolist() for m in venv.call("action_masks")] == info["action_mask"].tolist()
    assert venv.get_attr("action_space") == (ref.action_space,) * 5
    assert venv.get_attr("scenario")[4] is venv.scenario
    seeds = venv.np_random_seed
    assert len(seeds) == 5 and len(set(seeds)) == 5
    with pytest.raises(AttributeError):
        venv.get_attr("no_such_attribute")
    with pytest.raises(AttributeError):
        venv.call("reset")
    venv.close()
    assert venv.closed


def test_infeasible_actions_are_replaced_and_warned_once():
    n = 3
    venv = BOTVectorEnv("scenario1", num_envs=n)
    ref = Reference("scenario1", n)
    ref.reset(seed=0)
    venv.reset(seed=0)
    deepest = np.full(n, venv.lattice.n_actions - 1)  # +50 m every step: soon infeasible
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(9):
            exp = ref.step(deepest)
            got = venv.step(deepest)
            assert_step_equal(exp, got)
    ours = [w for w in caught if "BOTVectorEnv" in str(w.message)]
    assert len(ours) == 1 and "nearest feasible move" in str(ours[0].message)
    assert got[4]["action_replaced"].all()
    assert (got[4]["applied_action"] != got[4]["requested_action"]).all()


#: scenario 3 heading north 2 km west of the area's east edge, turning east at time index 40
#: (coarse acoustics, no TMA): a carrier that went east reaches the edge before the turn and then
#: has no feasible move (tests/bot_env/envs/test_no_feasible_move.py)
EDGE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    },
    "area": {"x": [-20000.0, 2000.0], "y": [-40000.0, 40000.0]},
    "carrier": {
        "heading_deg": 0.0,
        "manoeuvres": [{"start_step": 40, "duration_steps": 1, "turn_rate_deg_per_step": 90.0}],
    },
    "tma": None,
    "state_source": "true",
}


@pytest.mark.parametrize("features", [None, "planner"])
def test_no_feasible_move_holds_course_as_in_botenv(features):
    """Issue 13: envs that run out of feasible moves hold course (the mask holds the moves
    closest to the limits, info["no_feasible_move"]), as BOTEnv does, bit for bit, through
    the episode ends and the autoresets; each env warns once per episode. With the planner
    features too (a masked move takes the cost of the holding move applied)."""
    n = 4
    venv = BOTVectorEnv("scenario3", num_envs=n, observation_features=features, **EDGE)
    ref = Reference("scenario3", n, observation_features=features, **EDGE)
    obs_r, info_r = ref.reset(seed=11)
    obs_v, info_v = venv.reset(seed=11)
    np.testing.assert_array_equal(obs_v, obs_r)
    assert_same(info_r, info_v)
    east = venv.lattice.offset_to_index(np.array([100.0, 0.0, 0.0]))
    rng = np.random.default_rng(0)
    flagged = np.zeros(n, dtype=int)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(2 * 23 + 2):  # two episodes, their autoresets, one more step
            # envs 0 and 2 always ask east (1 random moves, 3 east or anything in the mask)
            actions = random_actions(rng, info_v["action_mask"], p_any=0.3)
            actions[[0, 2]] = east
            if rng.random() < 0.5:
                actions[3] = east
            expected = ref.step(actions)
            got = venv.step(actions)
            assert_step_equal(expected, got)
            info_v = got[4]
            flagged += info_v["no_feasible_move"]
            assert info_v["action_mask"].any(axis=1).all()
            assert np.isfinite(got[1]).all()
    assert flagged[0] > 0 and flagged[2] > 0
    ours = [str(w.message) for w in caught if "BOTVectorEnv: env" in str(w.message)]
    theirs = [str(w.message) for w in caught if str(w.message).startswith("BOTEnv: no feasible")]
    assert len(ours) == len(theirs) >= 4  # envs 0 and 2, once in each of their two episodes
    assert sum("env 0:" in m for m in ours) == 2


def test_diverged_estimates_are_clipped_as_in_botenv():
    """An estimate 2000 km away (put in with set_state, in both) gives an observation outside
    its bounds: clipped exactly as BOTEnv clips it, warned once per vector env."""
    venv = BOTVectorEnv("scenario3", num_envs=2, horizon_steps=3)
    ref = Reference("scenario3", 2, horizon_steps=3)
    ref.reset(seed=1)
    venv.reset(seed=1)
    far, cov = np.array([2.0e6, 0.0, 1.0e4, 0.0, 300.0]), np.diag([1e6, 1.0, 1e6, 1.0, 4.0])
    ref.envs[0].tma.set_state([0], far[None], cov[None])
    venv.tma.set_state([0], far[None], cov[None])
    zero = np.full(2, venv.lattice.zero_action)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(2):
            got = venv.step(zero)
            assert_step_equal(ref.step(zero), got)
    assert got[0][0, 4] == venv.single_observation_space.high[4]  # clipped to +1000 km
    assert got[4]["tma_mean"][0, 0, 0] > 1.9e6  # info keeps the raw value
    ours = [w for w in caught if str(w.message).startswith("BOTVectorEnv: observation")]
    assert len(ours) == 1


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"num_envs": 0}, ["num_envs", "0", ">= 1"]),
        ({"num_envs": 2.5}, ["num_envs", "2.5", "integer"]),
        ({"num_envs": "4"}, ["num_envs", "'4'"]),
        ({"render_mode": "rgb_array"}, ["render_mode", "rgb_array"]),
        ({"horizon_steps": 0}, ["horizon_steps", "0"]),
    ],
)
def test_bad_construction_is_a_clear_error(kwargs, words):
    with pytest.raises(ConfigError) as err:
        BOTVectorEnv("scenario1", **kwargs)
    for word in words:
        assert word in str(err.value)


@pytest.mark.parametrize(
    ("actions", "words"),
    [
        (np.array([1, 2]), ["actions", "shape (2,)", "shape (3,)"]),
        (np.array([[1, 2, 3]]), ["actions", "(1, 3)"]),
        (np.array([1.0, 2.7, 3.0]), ["actions[1]", "2.7", "never truncated"]),
        (np.array([True, False, True]), ["actions", "bool"]),
        (np.array(["a", "b", "c"]), ["actions", "<U1"]),
        (np.array([0, 5, 1]), ["actions[1]", "5", "[0, 4]"]),
        (np.array([0, 1, -1]), ["actions[2]", "-1", "[0, 4]"]),
        (np.array([0, np.nan, 1]), ["actions[1]", "nan"]),
    ],
)
def test_bad_actions_are_a_clear_error(actions, words):
    venv = BOTVectorEnv("scenario1", num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(ConfigError) as err:
        venv.step(actions)
    for word in words:
        assert word in str(err.value)
    venv.step(np.array([2.0, 2, 2]))  # integer-valued floats are fine


def test_bad_seeds_and_options_are_clear_errors():
    venv = BOTVectorEnv("scenario1", num_envs=2)
    with pytest.raises(RuntimeError, match="before reset"):
        venv.step(np.array([2, 2]))
    for seed in (-1, [1], [1, 2, 3], [1, -2], 1.5, True, "0"):
        with pytest.raises(ConfigError, match="seed"):
            venv.reset(seed=seed)
    for mask in ([True, False], np.array([1, 0]), np.zeros(2, dtype=bool), np.ones(3, bool)):
        with pytest.raises(ConfigError, match="reset_mask"):
            venv.reset(options={"reset_mask": mask})
    obs, _ = venv.reset(seed=np.int64(3))
    np.testing.assert_array_equal(obs[1], BOTEnv("scenario1").reset(seed=4)[0])


def test_track_reinitializations_equal_botenvs():
    """Two episodes whose divergence test fires (close passes: seed 6114 of the issue's
    reproducer and seed 31016, with random feasible moves drawn from
    ``default_rng(10000 + seed)``): the vector env restarts the same tracks at the same steps,
    and its ``tma_reinitialized`` /
    ``tma_reinitializations`` infos equal the BOTEnvs', bit for bit."""
    seeds = [6114, 31016]
    zero = {"prior_velocity": "zero"}  # the velocity prior these close passes diverged with
    venv = BOTVectorEnv("scenario3", num_envs=2, tma=zero)
    ref = Reference("scenario3", 2, tma=zero)
    _, info_r = ref.reset(seed=seeds)
    _, info_v = venv.reset(seed=seeds)
    assert_same(info_r, info_v)
    rngs = [np.random.default_rng(10_000 + s) for s in seeds]
    mask = info_v["action_mask"]
    fired = np.zeros(2, dtype=bool)
    for _ in range(venv.scenario.horizon_steps):
        actions = np.array([rng.choice(np.flatnonzero(mask[i])) for i, rng in enumerate(rngs)])
        expected = ref.step(actions)
        got = venv.step(actions)
        assert_step_equal(expected, got)
        mask = got[4]["action_mask"]
        fired |= got[4]["tma_reinitialized"]
    assert fired.all()
    assert got[4]["tma_reinitializations"].dtype == np.int64
    assert (got[4]["tma_reinitializations"][:, 0] >= 1).all()
