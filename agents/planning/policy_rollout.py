"""A learned policy's cost-to-go on sampled futures: the ``rl`` base of rollout.

One branch of a :class:`~bot_env.sim.core.Simulator` per candidate first move and sampled
future, stepped in lockstep (docs/method.md, "Rollout over a learned policy"). Recurrent
policies are refused: a branch does not have the real episode's hidden state.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.planning.lattice_mdp import simulate_paths
from agents.rl.algorithms import ALGOS
from bot_env.mission import Mission
from bot_env.sim import BranchState, Simulator
from bot_env.sim.observation import observation_space
from bot_env.validation import ConfigError, fail

#: algorithms whose policies rollout can simulate (stateless given the observation)
ROLLOUT_ALGOS = tuple(a for a in ALGOS if a != "recurrent_ppo")
#: observation variants a base model may have been trained on (``BOTEnv(observation_features)``)
FEATURE_CHOICES = (None, "planner")


def sample_futures(
    mission: Mission, info: Mapping[str, Any], n: int, rng: np.random.Generator
) -> np.ndarray:
    """Target futures (n, R + 1, K, 4) from the present belief, for simulated measurements.

    With TMA, each target's initial state is drawn from its UKF posterior (5-D: x, vx, y, vy,
    f0) *conditioned on f0 = the scenario's tonal frequency* (why: docs/method.md); a target
    without a track yet, from its prior law carried to the present. Without TMA, the belief
    (the known state). Each path then follows the target's motion model.

    Parameters
    ----------
    info : mapping
        The decision view (``steps_remaining``, the belief, the TMA keys).
    n : int
        Number of futures S.
    """
    sc = mission.scenario
    steps, t0 = int(info["steps_remaining"]), int(info["time_index"])
    mean4, cov4, _ = info["belief_mean"], info["belief_cov"], info["belief_known"]
    out = np.empty((n, steps + 1, mission.n_targets, 4))
    for k, model in enumerate(mission.target_models):
        m, c = np.asarray(mean4[k], dtype=float), np.asarray(cov4[k], dtype=float)
        if "tma_mean" in info:
            if bool(info["tma_initialized"][k]):
                mu, p = np.asarray(info["tma_mean"][k]), np.asarray(info["tma_cov"][k])
                p = 0.5 * (p + p.T)
                gain = p[:4, 4] / p[4, 4] if p[4, 4] > 0.0 else np.zeros(4)
                m = mu[:4] + gain * (sc.targets[k].tonal_frequency - mu[4])
                c = p[:4, :4] - np.outer(gain, p[4, :4])
            else:  # no track yet: the prior law, carried to the present
                tgt = sc.targets[k]
                m, c = model.moments(np.asarray(tgt.initial_mean), np.asarray(tgt.initial_cov), t0)
        out[:, :, k, :] = simulate_paths(model, m, c, n, steps, rng)
    return out


def parse_model_spec(spec: Any, field: str) -> tuple[str, str]:
    """``"ALGO:PATH"`` as (algo, path), or a ConfigError naming ``field``."""
    allowed = f"'ALGO:PATH' of a committed model, ALGO in {list(ROLLOUT_ALGOS)}"
    if not isinstance(spec, str) or ":" not in spec:
        raise fail(field, spec, allowed)
    algo, path = spec.split(":", 1)
    if algo == "recurrent_ppo":
        raise fail(field, spec, f"{allowed} (a recurrent policy needs its episode's history)")
    if algo not in ROLLOUT_ALGOS or not path:
        raise fail(field, spec, allowed)
    return algo, path


class LearnedPolicy:
    """A committed SB3 model deciding for a batch of simulated observations.

    Parameters
    ----------
    mission : Mission
        The mission it acts in (its scenario must be the model's).
    spec : str
        ``"ALGO:PATH"``, checked by :func:`agents.rl.model_loading.load_model`; a model of the
        planner features is recognised by its observation space.

    Attributes
    ----------
    algo : str
    path : Path
    observation_features : None or "planner"
        The observation its branches build.
    """

    def __init__(self, mission: Mission, spec: str, field: str = "rollout.model") -> None:
        from agents.rl.model_loading import load_model

        self.algo, path = parse_model_spec(spec, field)
        self.path = Path(path)
        n_actions = mission.lattice.n_actions
        action_space = gym.spaces.Discrete(n_actions)
        name = mission.scenario.name
        first: ConfigError | None = None
        for features in FEATURE_CHOICES:
            obs_space = observation_space(mission.n_targets, features, n_actions)
            try:
                loaded = load_model(self.algo, self.path, obs_space, action_space, name, name)
            except ConfigError as err:
                first = first or err
                if "observation space" not in str(err):
                    raise
                continue
            self.model, self.normalizer = loaded.model, loaded.normalizer
            # a planner-feature model accepted on the default observation: the branches build
            # those features themselves
            self.observation_features = loaded.features or features
            break
        else:
            assert first is not None
            raise first

    def actions(self, obs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """The policy's deterministic moves (int64 (N,)) for observations (N, d), masks (N, A)."""
        x = obs if self.normalizer is None else self.normalizer.normalize_obs(obs)
        kwargs: dict[str, Any] = {"deterministic": True}
        if self.algo == "maskable_ppo":
            kwargs["action_masks"] = masks
        action, _ = self.model.predict(x, **kwargs)
        return np.asarray(action, dtype=np.int64).reshape(-1)


class PolicyBranches:
    """The cost-to-go of a learned policy after each first move, on sampled futures.

    Parameters
    ----------
    mission : Mission
    policy : LearnedPolicy
        The base policy.

    Notes
    -----
    One :class:`~bot_env.sim.core.Simulator` per number of branches is built on first use and
    kept; it runs on the mission's own world.
    """

    def __init__(self, mission: Mission, policy: LearnedPolicy) -> None:
        self.mission = mission
        self.policy = policy
        self._sims: dict[int, Simulator] = {}

    def simulator(self, n: int) -> Simulator:
        """The simulator of ``n`` branches (built once)."""
        sim = self._sims.get(n)
        if sim is None:
            sim = Simulator(self.mission, n, self.policy.observation_features)
            self._sims[n] = sim
        return sim

    def costs(
        self,
        state: BranchState,
        first: np.ndarray,
        targets: np.ndarray,
        meas_noise: np.ndarray,
        detect_draws: np.ndarray,
    ) -> tuple[np.ndarray, int]:
        """Total cost (dB, (A, S)) of each first move followed by the policy, on each future.

        Parameters
        ----------
        state : BranchState
            The present.
        first : np.ndarray of int, shape (A,)
            Candidate first moves (feasible now).
        targets : np.ndarray, shape (S, R + 1, K, 4)
            Sampled target futures from the present (row 0 the present state).
        meas_noise : np.ndarray, shape (S, R, K, 2)
        detect_draws : np.ndarray, shape (S, R, K)
            The futures' noise streams (standard normal, uniform), shared by all moves.

        Returns
        -------
        costs : np.ndarray, shape (A, S)
            Sum of the stage costs of the R steps (dB).
        base_action : int
            The policy's own move now, from the present observation (rebuilt from the state).
        """
        a, s = len(first), targets.shape[0]
        sim = self.simulator(a * s)
        rows = np.arange(a * s)
        rep = (a, *([1] * (targets.ndim - 1)))
        sim.start_branches(
            state, np.tile(targets, rep), np.tile(meas_noise, rep), np.tile(detect_draws, rep[:-1])
        )
        obs, _ = sim.observation(rows)
        base_action = int(self.policy.actions(obs[:1], sim.state.mask[:1])[0])
        acts = np.repeat(np.asarray(first, dtype=np.int64), s)
        total = np.zeros(a * s)
        for k in range(state.steps_remaining):  # an unmasked policy's moves are replaced
            total += sim.step(rows, acts).cost
            if k + 1 < state.steps_remaining:
                obs, _ = sim.observation(rows)
                acts = self.policy.actions(obs, sim.state.mask)
        return total.reshape(a, s), base_action
