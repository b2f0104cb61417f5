"""SB3VecEnv: a BOTVectorEnv as an SB3 VecEnv, equal to DummyVecEnv over BOTEnvs; RL on it."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")

from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

from agents.rl.vec_adapter import SB3VecEnv
from bot_env.envs.bot_env import BOTEnv
from bot_env.envs.vector_env import BOTVectorEnv
from bot_env.validation import ConfigError


def assert_same(expected, got, path="info"):
    """Same keys, values and types (numpy arrays compared exactly, with their dtype)."""
    if isinstance(expected, dict):
        assert isinstance(got, dict) and set(got) == set(expected), (path, set(got) ^ set(expected))
        for key in expected:
            assert_same(expected[key], got[key], f"{path}[{key!r}]")
    elif isinstance(expected, np.ndarray):
        assert isinstance(got, np.ndarray) and got.dtype == expected.dtype, path
        np.testing.assert_array_equal(got, expected, err_msg=path)
    else:
        assert type(got) is type(expected) and got == expected, (path, got, expected)


def pair(scenario, n, **overrides):
    """(DummyVecEnv over n BOTEnvs, SB3VecEnv over a BOTVectorEnv) of the same scenario."""
    single = dict(overrides)
    dummy = DummyVecEnv([lambda: BOTEnv(scenario, **single) for _ in range(n)])
    ours = SB3VecEnv(BOTVectorEnv(scenario, num_envs=n, **overrides))
    return dummy, ours


@pytest.mark.parametrize("scenario", ["scenario1", "scenario4"])
def test_streams_equal_dummy_vec_env(scenario):
    """Observations, rewards, dones and infos (terminal_observation and TimeLimit.truncated
    included) equal DummyVecEnv's, through two episode ends; reset_infos too."""
    n = 3
    dummy, ours = pair(scenario, n, horizon_steps=4)
    dummy.seed(11)
    ours.seed(11)
    np.testing.assert_array_equal(ours.reset(), dummy.reset())
    for a, b in zip(dummy.reset_infos, ours.reset_infos, strict=True):
        assert_same(a, b)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(10):
        masks = ours.env_method("action_masks")
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        exp, got = dummy.step(actions), ours.step(actions)
        for e, g, name in zip(exp[:3], got[:3], ("obs", "rewards", "dones"), strict=True):
            assert g.dtype == e.dtype, name
            np.testing.assert_array_equal(g, e, err_msg=name)
        assert len(got[3]) == n
        for a, b in zip(exp[3], got[3], strict=True):
            assert_same(a, b)
        if got[2].any():
            ends += 1
            assert all("terminal_observation" in got[3][i] for i in np.flatnonzero(got[2]))
            for a, b in zip(dummy.reset_infos, ours.reset_infos, strict=True):
                assert_same(a, b)
        else:
            assert not any("terminal_observation" in info for info in got[3])
    assert ends == 2


def test_vec_env_sanity_and_masks():
    """check_env-like sanity (SB3's check_env is for single envs): spaces, dtypes, the
    MaskablePPO hooks, attributes, VecNormalize on top, info_keys, clear errors."""
    from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported

    venv = BOTVectorEnv("scenario1", num_envs=4, horizon_steps=3)
    env = SB3VecEnv(venv, info_keys=())
    assert isinstance(env, VecEnv) and env.num_envs == 4
    assert env.observation_space == venv.single_observation_space
    assert env.action_space == venv.single_action_space
    assert env.render_mode is None and env.get_attr("render_mode") == [None] * 4
    obs = env.reset()
    assert obs.shape == (4, *env.observation_space.shape) and obs.dtype == np.float32
    assert all(env.observation_space.contains(o) for o in obs)
    assert is_masking_supported(env)
    masks = get_action_masks(env)
    assert masks.shape == (4, env.action_space.n) and masks.dtype == np.bool_
    np.testing.assert_array_equal(masks, venv.action_masks())
    assert len(env.env_method("action_masks", indices=[1, 3])) == 2
    assert env.get_attr("scenario", indices=0)[0] is venv.scenario
    assert env.has_attr("lattice") and not env.has_attr("no_such_attribute")
    assert env.env_is_wrapped(VecNormalize) == [False] * 4
    for _ in range(3):
        obs, rewards, dones, infos = env.step(np.full(4, 2))
    assert rewards.dtype == np.float32 and dones.dtype == np.bool_ and dones.all()
    assert [sorted(i) for i in infos] == [["TimeLimit.truncated", "terminal_observation"]] * 4
    assert (obs[:, 3] == 1.0).all()  # the new episodes' first observation
    assert all(i["terminal_observation"][3] == 0.0 for i in infos)
    norm = VecNormalize(env, gamma=0.9)
    norm.reset()
    out = norm.step(np.full(4, 2))
    assert out[0].shape == obs.shape and np.isfinite(out[0]).all()
    assert get_action_masks(norm).shape == masks.shape
    with pytest.raises(ConfigError, match="venv"):
        SB3VecEnv(BOTEnv("scenario1"))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="actions"):
        env.step(np.full(3, 2))
    with pytest.raises(NotImplementedError):
        env.get_images()
    env.close()


@pytest.mark.filterwarnings("ignore:BOTVectorEnv.*infeasible:RuntimeWarning")  # unmasked PPO, DQN
def test_ppo_dqn_and_maskable_ppo_train_on_it():
    """PPO (with VecNormalize), DQN and MaskablePPO run ~2000 steps without error (that they
    learn: :func:`test_ppo_and_maskable_ppo_learn_on_it`)."""
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import DQN, PPO

    torch.set_num_threads(1)
    small = {"net_arch": [16]}
    env = VecNormalize(SB3VecEnv(BOTVectorEnv("scenario1", num_envs=8, horizon_steps=10)))
    ppo = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, policy_kwargs=small, seed=0)
    ppo.learn(2048)
    assert ppo.num_timesteps >= 2000
    env = SB3VecEnv(BOTVectorEnv("scenario3", num_envs=8, horizon_steps=5), info_keys=())
    mppo = MaskablePPO(
        "MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, policy_kwargs=small, seed=0
    )
    mppo.learn(2048)
    assert mppo.num_timesteps >= 2000
    obs = env.reset()
    actions, _ = mppo.predict(obs, action_masks=env.action_masks(), deterministic=True)
    assert env.action_masks()[np.arange(8), actions].all()
    env = SB3VecEnv(BOTVectorEnv("scenario1", num_envs=4, horizon_steps=10), info_keys=())
    dqn = DQN("MlpPolicy", env, learning_starts=100, buffer_size=1000, policy_kwargs=small, seed=0)
    dqn.learn(600)
    assert dqn.num_timesteps >= 600


def _mean_cost(policy, masked: bool) -> float:
    """Mean stage cost (dB/step) of ``policy`` (deterministic) on 16 fixed scenario 1 episodes."""
    vec = BOTVectorEnv("scenario1", num_envs=8, horizon_steps=40)
    env = SB3VecEnv(vec, info_keys=())
    env.seed(100)
    obs, returns, steps, costs = env.reset(), np.zeros(8), np.zeros(8), []
    while len(costs) < 16:
        if masked:
            action = policy.predict(obs, action_masks=env.action_masks(), deterministic=True)[0]
        else:
            action = policy.predict(obs, deterministic=True)[0]
        obs, rewards, dones, _ = env.step(action)
        returns += rewards
        steps += 1
        for i in np.flatnonzero(dones):  # reward = -reward_scale * cost
            costs.append(-returns[i] / steps[i] / vec.scenario.reward_scale)
            returns[i] = steps[i] = 0
    env.close()
    return float(np.mean(costs))


@pytest.mark.filterwarnings("ignore:BOTVectorEnv.*infeasible:RuntimeWarning")  # unmasked PPO
@pytest.mark.parametrize("algo", ["ppo", "maskable_ppo"])
def test_ppo_and_maskable_ppo_learn_on_it(algo):
    """Trained 8192 steps on scenario 1's whole mission, the policy's mean cost on 16 fixed
    episodes is at least 2 dB/step below the same policy's untrained (training seeds 0 and 1).

    Measured (busy machine, this test's settings, seeds 0-2): PPO 4.6-5.5 dB/step better,
    MaskablePPO 3.6-4.9 (seeds 0-3); the random feasible policy's cost on these episodes is
    75.6 dB, the untrained ones' 79.0-79.3 and the trained ones' 73.6-75.7. DQN at this budget
    does not learn (-1.3 to +0.4 dB/step), so it is left to the converged models' benchmarks.
    """
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    masked = algo == "maskable_ppo"
    for seed in (0, 1):
        env = SB3VecEnv(BOTVectorEnv("scenario1", num_envs=8, horizon_steps=40), info_keys=())
        model = (MaskablePPO if masked else PPO)(
            "MlpPolicy",
            env,
            n_steps=64,
            batch_size=128,
            n_epochs=4,
            learning_rate=3e-3,
            gamma=0.9,
            policy_kwargs={"net_arch": [32]},
            seed=seed,
        )
        untrained = _mean_cost(model, masked)
        model.learn(8192)
        trained = _mean_cost(model, masked)
        assert trained < untrained - 2.0, (algo, seed, untrained, trained)
        env.close()


def test_bot_train_on_the_native_vector_env_gives_the_dummy_vec_env_model(tmp_path):
    """Same seed, same settings: training on the native vector env (the fast path) gives the
    very model SB3's DummyVecEnv of BOTEnvs gives - the same episodes, in the same order."""
    import pickle

    import torch

    from agents.rl.train import train

    torch.set_num_threads(1)
    runs = {}
    for vec in ("dummy", "native"):
        over = {"vec": vec, "n_envs": 4, "n_steps": 128, "eval_freq": 1024, "eval_episodes": 2}
        runs[vec] = train(
            "ppo", "bot_env/Scenario1-v0", 1024, 3, tmp_path / vec, progress=False, overrides=over
        )
    from stable_baselines3 import PPO

    params = [
        torch.cat(
            [p.flatten() for p in PPO.load(str(d / "model.zip"), device="cpu").policy.parameters()]
        )
        for d in runs.values()
    ]
    assert torch.equal(params[0], params[1])
    stats = [pickle.loads((d / "vecnormalize.pkl").read_bytes()) for d in runs.values()]
    np.testing.assert_array_equal(stats[0].obs_rms.mean, stats[1].obs_rms.mean)
