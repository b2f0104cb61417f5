"""One trial of a tuning study (:mod:`agents.experiments.tuning`): training and evaluations."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import optuna

from agents.experiments.tuning_config import StudyConfig
from agents.experiments.tuning_space import hyperparameters, sample, search_space
from agents.rl.hyperparameters import split_run_settings
from bot_env.registration import ALL_SCENARIO_IDS
from bot_env.validation import ConfigError


class HeldOutEvaluation:
    """Mean cost per step (dB) of a model's deterministic policy on fixed held-out episodes.

    The episodes run together in one :class:`~bot_env.envs.vector_env.BOTVectorEnv`, reset
    with the same seeds at every call, so every evaluation of every trial scores the same ones.

    Parameters
    ----------
    env_id : str
    env_kwargs : dict
        Scenario overrides (those of training).
    seeds : list of int
        One seed per episode.
    masked : bool
        Pass the env's action masks to ``predict`` (MaskablePPO).
    """

    def __init__(
        self, env_id: str, env_kwargs: dict[str, Any], seeds: list[int], masked: bool
    ) -> None:
        from bot_env.envs.vector_env import BOTVectorEnv

        self.env = BOTVectorEnv(ALL_SCENARIO_IDS[env_id], num_envs=len(seeds), **env_kwargs)
        self.seeds = list(seeds)
        self.masked = masked

    def __call__(self, model: Any) -> float:
        """The mean over episodes of each episode's mean stage cost (dB per step).

        Observations go through the training ``VecNormalize`` statistics (not updated here).
        """
        vecnorm = model.get_vec_normalize_env()
        obs, _ = self.env.reset(seed=self.seeds)
        n = len(self.seeds)
        total = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        done = np.zeros(n, dtype=bool)
        while not done.all():
            x = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
            if self.masked:
                masks = self.env.action_masks()
                action, _ = model.predict(x, deterministic=True, action_masks=masks)
            else:
                action, _ = model.predict(x, deterministic=True)
            obs, _, terminated, truncated, info = self.env.step(action)
            active = ~done
            total[active] += np.asarray(info["cost"], dtype=float)[active]
            steps[active] += 1
            done |= np.asarray(terminated) | np.asarray(truncated)
        return float(np.mean(total / steps))

    def close(self) -> None:
        """Close the vector env."""
        self.env.close()


def _trial_callback(
    trial: optuna.Trial, evaluate: Callable[[Any], float], eval_every: int, timesteps: int
) -> Any:
    """An SB3 callback: held-out evaluations at ``k * eval_every`` < timesteps, and pruning.

    A point is reported at its nominal step, evaluated at the first step at or after it
    (``callback.actual_steps``).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class TrialCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_point = eval_every
            self.pruned = False
            self.actual_steps: dict[int, int] = {}

        def _on_step(self) -> bool:
            if self.next_point >= timesteps or self.num_timesteps < self.next_point:
                return True
            point = self.next_point
            self.next_point += eval_every
            value = evaluate(self.model)
            self.actual_steps[point] = int(self.num_timesteps)
            trial.report(value, point)
            if trial.should_prune():
                self.pruned = True
                return False
            return True

    return TrialCallback()


def objective(trial: optuna.Trial, cfg: StudyConfig, base: dict[str, Any]) -> float:
    """Train one trial and return its final held-out mean cost (dB per step).

    Raises ``optuna.TrialPruned`` when the pruner stops the trial or the training diverges
    (a ``ValueError`` other than ConfigError, or ``FloatingPointError``; kept as ``error``).
    """
    import torch

    from agents.rl.hyperparameters import policy_kwargs
    from agents.rl.training_envs import normalized_training_env, training_env_kwargs
    from agents.rl.training_models import make_model

    torch.set_num_threads(1)
    entry = hyperparameters(
        cfg.algo, sample(trial, search_space(cfg.algo, cfg.timesteps)), cfg.n_envs, base
    )
    trial.set_user_attr("hyperparameters", entry)
    settings, params = split_run_settings(cfg.algo, entry)
    kwargs = training_env_kwargs(cfg.env_id, cfg.env_kwargs)
    pk = policy_kwargs(params.pop("policy_kwargs", None))
    evaluate = HeldOutEvaluation(cfg.env_id, kwargs, cfg.eval_seeds, cfg.algo == "maskable_ppo")
    callback = _trial_callback(trial, evaluate, cfg.eval_every, cfg.timesteps)
    venv = None
    try:
        venv = normalized_training_env(cfg.env_id, cfg.seed, settings, kwargs, params["gamma"])
        model = make_model(cfg.algo, venv, cfg.seed, settings, params, pk)
        model.learn(total_timesteps=cfg.timesteps, callback=callback)
        trial.set_user_attr("steps", int(model.num_timesteps))
        if callback.pruned:
            trial.set_user_attr("eval_steps", callback.actual_steps)
            raise optuna.TrialPruned(f"pruned at {max(callback.actual_steps)} steps")
        value = evaluate(model)
    except ConfigError:
        raise
    except (ValueError, FloatingPointError) as err:  # diverged (NaN logits, ...): as rl-zoo3
        trial.set_user_attr("error", f"{type(err).__name__}: {err}")
        raise optuna.TrialPruned(f"training failed: {err}") from err
    finally:
        if venv is not None:
            venv.close()
        evaluate.close()
    trial.set_user_attr("eval_steps", {**callback.actual_steps, cfg.timesteps: model.num_timesteps})
    trial.report(value, cfg.timesteps)
    return value
