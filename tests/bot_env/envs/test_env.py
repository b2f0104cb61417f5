"""The Gymnasium surface of BOTEnv, over the registry, plus the env's own physics."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import bot_env
from bot_env.envs.bot_env import BOTEnv
from bot_env.validation import ConfigError

INFEASIBLE_WARNING = r"BOTEnv: action \d+ .* is infeasible"  # the env's replacement warning
IDS = sorted(bot_env.SCENARIO_IDS)


def rollout(env, seed, actions=None, steps=None):
    """Run an episode; returns the list of (obs, reward, terminated, truncated, info)."""
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info)]
    rng = np.random.default_rng(seed)
    k = 0
    while True:
        mask = info["action_mask"]
        a = actions[k] if actions is not None else int(rng.choice(np.flatnonzero(mask)))
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        k += 1
        if term or trunc or (steps is not None and k >= steps):
            return out


def assert_same(a, b, path="info"):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for key in a:
            assert_same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)  # see the SB3 test below
        gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_passes_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker steps with unseeded random actions; an infeasible one gets the env's
        # documented replacement warning, which is behaviour, not a checker complaint
        warnings.filterwarnings("ignore", message=INFEASIBLE_WARNING)
        sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_actions_same_episode(env_id):
    a, b = gym.make(env_id), gym.make(env_id)
    ra = rollout(a, seed=11)
    actions = [step[4]["applied_action"] for step in ra[1:]]
    rb = rollout(b, seed=11, actions=actions)
    assert len(ra) == len(rb)
    for (oa, ra_, ta, tra, ia), (ob, rb_, tb, trb, ib) in zip(ra, rb, strict=True):
        np.testing.assert_array_equal(oa, ob)
        assert (ra_, ta, tra) == (rb_, tb, trb)
        assert_same(ia, ib)


def test_different_seeds_give_different_targets():
    env = gym.make("bot_env/Scenario1-v0")
    ends = []
    for seed in (1, 2):
        rollout(env, seed=seed, actions=[2] * 40)
        ends.append(env.unwrapped.privileged().episode_record().targets[-1])
    assert not np.allclose(ends[0], ends[1])


@pytest.mark.parametrize("env_id", IDS)
def test_episode_length_and_termination(env_id):
    env = gym.make(env_id)
    horizon = env.unwrapped.scenario.horizon_steps
    steps = rollout(env, seed=0)
    assert len(steps) - 1 == horizon
    assert steps[-1][2] is True  # the mission is over: a true terminal state
    assert steps[-1][3] is False  # never truncated: the env terminates itself, no TimeLimit
    assert all(not s[2] and not s[3] for s in steps[:-1])
    assert steps[-1][0][3] == 0.0  # no time left
    assert env.spec.max_episode_steps is None


@pytest.mark.parametrize("horizon", [5, 60])
def test_horizon_override_is_honoured_not_truncated(horizon):
    # the registered file says 40 steps; an override must run its own length, neither cut at
    # 40 (a TimeLimit from the file) nor flagged truncated
    env = gym.make("bot_env/Scenario1-v0", horizon_steps=horizon)
    steps = rollout(env, seed=3)
    assert len(steps) - 1 == horizon
    assert steps[-1][2] is True and steps[-1][3] is False
    assert not any(s[3] for s in steps)


def test_reward_is_minus_scaled_cost_and_terms_add_up():
    env = gym.make("bot_env/Scenario2-v0")
    for _obs, r, _term, _trunc, info in rollout(env, seed=5)[1:]:
        terms = info["cost_terms"]
        assert info["cost"] == pytest.approx(0.5 * terms["C_W"][0] + 0.5 * terms["C_W"][1])
        assert r == pytest.approx(-0.01 * info["cost"])


def test_cost_is_the_field_at_the_carrier():
    """C^W is the target's own PyRAM field read at the carrier's range and depth."""
    env = gym.make("bot_env/Scenario1-v0").unwrapped
    obs, info = env.reset(seed=0)
    _, _, _, _, info = env.step(env.lattice.zero_action)
    c, w = info["carrier_position"], env.privileged().episode_record().targets[-1, 0]
    r = np.hypot(w[0] - c[0], w[2] - c[1])
    field = env.world.target_loss_models[0].field(500.0)
    assert info["cost_terms"]["C_W"][0] == pytest.approx(float(field.tl(r, c[2])))
    assert info["cost"] == pytest.approx(info["cost_terms"]["C_W"][0])
    # detection by the sonar equation: SE = SL - TL - (NL - DI) - DT
    assert info["signal_excess"][0] == pytest.approx(145 - info["cost"] - (65 - 15) - 10)
    assert info["detected"][0] == (info["signal_excess"][0] > 0)


def test_infeasible_action_is_replaced_flagged_and_warned_once():
    env = BOTEnv("scenario1", carrier={"position": [0.0, 0.0, 40.0]})
    env.reset(seed=0)
    mask = env.action_masks()
    np.testing.assert_array_equal(mask, [False, False, True, True, True])
    with pytest.warns(RuntimeWarning, match="infeasible"):
        _, _, _, _, info = env.step(0)  # -50 m from 40 m: above the surface margin
    assert info["action_replaced"] and info["requested_action"] == 0
    assert info["applied_action"] == 2  # nearest feasible move: no depth change
    assert info["carrier_position"][2] == pytest.approx(40.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, _, _, _, info = env.step(1)  # still infeasible: flagged, not warned again
    assert info["action_replaced"]


def test_bad_actions_and_overrides_are_clear_errors():
    env = gym.make("bot_env/Scenario1-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(99)
    for bad in (2.7, True, np.array([1, 2]), "2", None):
        with pytest.raises(ValueError, match=r"action: got .*allowed: an integer"):
            env.unwrapped.step(bad)
    assert not env.unwrapped.privileged().episode_record().controlled.any()  # nothing ran
    with pytest.raises(ConfigError, match="horizon_steps"):
        gym.make("bot_env/Scenario1-v0", horizon_steps=0)
    with pytest.raises(ConfigError, match=r"unknown key.*horizon"):
        gym.make("bot_env/Scenario1-v0", horizon=10)
    with pytest.raises(ConfigError, match=r"carrier.position\[2\].*700"):
        gym.make("bot_env/Scenario1-v0", carrier={"position": [0.0, 0.0, 700.0]})
    with pytest.raises(ConfigError, match=r"targets.0..depth.*2500"):
        gym.make(
            "bot_env/Scenario1-v0",
            targets=[
                {
                    "depth": 2500.0,
                    "initial_mean": [1e4, 0, 0, 0],
                    "sigma_eps": 0.0,
                    "tonal_frequency": 300.0,
                    "source_level": 140.0,
                }
            ],
        )


def test_user_scenario_file(tmp_path):
    import yaml

    from bot_env.scenario import read_scenario_dict

    spec = read_scenario_dict("scenario1")
    spec["name"] = "mine"
    spec["horizon_steps"] = 5
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(spec))
    env = BOTEnv(str(path))
    assert env.scenario.name == "mine"
    assert len(rollout(env, seed=0)) == 6


def test_sync_vector_env():
    envs = gym.make_vec("bot_env/Scenario1-v0", num_envs=2, vectorization_mode="sync")
    obs, info = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 13)
    obs, r, term, trunc, info = envs.step(np.array([0, 4]))
    assert r.shape == (2,) and obs.dtype == np.float32
    envs.close()


def test_render_rgb_array_and_episode_png(tmp_path):
    from bot_env.render.episode import save_episode_png

    env = gym.make("bot_env/Scenario1-v0", render_mode="rgb_array")
    rollout(env, seed=0, steps=5)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 10  # not a blank image
    record = env.unwrapped.privileged().episode_record()
    path = save_episode_png(record, tmp_path / "ep.png", env.unwrapped.world, dpi=50)
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_integer_valued_actions_of_any_kind_are_accepted():
    a, b = gym.make("bot_env/Scenario1-v0"), gym.make("bot_env/Scenario1-v0")
    a.reset(seed=4)
    b.reset(seed=4)
    for action in (np.int64(3), np.array(3), np.array([3]), 3.0):
        ra = a.step(action)
        rb = b.step(3)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1] and ra[4]["applied_action"] == 3


def test_action_mask_in_info_does_not_alias_the_env():
    """Editing info["action_mask"] in place must not change which moves are feasible."""
    env = BOTEnv("scenario1", carrier={"position": [0.0, 0.0, 40.0]})
    _, info = env.reset(seed=0)
    before = env.action_masks()
    info["action_mask"][:] = True  # the caller scribbles on its copy
    np.testing.assert_array_equal(env.action_masks(), before)
    with pytest.warns(RuntimeWarning, match="infeasible"):
        _, _, _, _, info = env.step(0)  # still infeasible: replaced
    assert info["action_replaced"]
    mask = env.action_masks()
    mask[:] = False  # the method's result is a copy too
    assert env.action_masks().any()


@pytest.mark.parametrize("env_id", IDS)
def test_env_pickles_without_its_fields_and_continues_identically(env_id):
    import pickle

    env = gym.make(env_id).unwrapped
    env.reset(seed=8)
    for a in (env.lattice.zero_action, 0):
        env.step(a)
    data = pickle.dumps(env)  # with the standard library: no lambda, no module in the state
    fields_bytes = sum(f.values.nbytes for f in env.world.cw_fields)
    assert len(data) < 0.05 * fields_bytes  # the TL fields stay behind (reloaded from cache)
    twin = pickle.loads(data)
    assert twin.world.cw_fields[0] is not env.world.cw_fields[0]
    np.testing.assert_array_equal(twin.world.cw_fields[0].values, env.world.cw_fields[0].values)
    for a in (1, env.lattice.zero_action, 2):
        ra, rb = env.step(a), twin.step(a)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
        assert_same(ra[4], rb[4])


def test_true_target_states_are_not_in_info():
    env = gym.make("bot_env/Scenario3-v0")
    _, info = env.reset(seed=1)
    _, _, _, _, step_info = env.step(22)
    for i in (info, step_info):
        assert "true_target_states" not in i
        assert {"belief_mean", "belief_cov", "belief_known", "time_index"} <= set(i)


def test_the_record_does_not_alias_the_info_given_to_the_caller():
    env = gym.make("bot_env/Scenario3-v0", horizon_steps=3)
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(22)
    before = env.unwrapped.privileged().episode_record()
    for key in ("carrier_position", "detected", "counter_detected", "tma_mean", "tma_cov"):
        info[key][...] = 0  # the caller scribbles on its info
    info["cost_terms"]["C_W"][...] = 0
    after = env.unwrapped.privileged().episode_record()
    for name in ("carrier", "detected", "counter_detected", "tma_mean", "tma_cov", "cw"):
        np.testing.assert_array_equal(getattr(after, name), getattr(before, name), err_msg=name)
