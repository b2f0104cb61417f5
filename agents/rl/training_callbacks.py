"""The callbacks of a training run: held-out evaluations with their costs, and checkpoints.

:func:`training_callbacks` gives SB3's ``EvalCallback`` (sb3-contrib's
``MaskableEvalCallback`` for MaskablePPO) extended to collect each evaluation episode's cost
(:class:`CostEvalCallback`), with :class:`SaveStatistics` saving the best model's VecNormalize
statistics and :class:`LearningCurve` appending each evaluation to ``learning_curve.csv``
(:data:`CURVE_FIELDS`), and SB3's ``CheckpointCallback``.
"""

from __future__ import annotations

import csv
import functools
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from agents.rl.hyperparameters import RunSettings

#: the columns of ``learning_curve.csv``
CURVE_FIELDS = ["timesteps", "mean_reward", "std_reward", "mean_cost", "std_cost"]


class _CostMixin:
    """An EvalCallback that also collects each evaluation episode's mean cost (dB per step).

    SB3's EvalCallback calls ``_log_success_callback`` (its hook for the success rate) after
    every evaluation step with the step's ``info``: extending it reads ``info["cost"]`` without
    copying the evaluation loop. ``episode_costs`` holds the last evaluation's episodes.

    With ``replay_seed`` set, every evaluation re-seeds the evaluation env with it and plays the
    same held-out episodes: the points of the learning curve are paired (docs/rl.md).
    """

    n_calls: int
    logger: Any
    episode_costs: list[float]
    eval_freq: int
    eval_env: Any
    replay_seed: int | None = None

    def _on_step(self) -> bool:
        evaluates = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluates and self.replay_seed is not None:
            self.eval_env.seed(self.replay_seed)
        return bool(super()._on_step())  # type: ignore[misc]

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)  # type: ignore[misc]
        if getattr(self, "_cost_call", None) != self.n_calls:  # a new evaluation
            self._cost_call = self.n_calls
            self.episode_costs = []
            self._sums: dict[int, tuple[float, int]] = {}
        i = int(locals_["i"])
        total, steps = self._sums.get(i, (0.0, 0))
        total, steps = total + float(locals_["info"]["cost"]), steps + 1
        if locals_["done"]:
            self.episode_costs.append(total / steps)
            self._sums[i] = (0.0, 0)
            self.logger.record("eval/mean_cost", float(np.mean(self.episode_costs)))
        else:
            self._sums[i] = (total, steps)


class CostEvalCallback(_CostMixin, EvalCallback):
    """SB3's ``EvalCallback`` that also collects the episodes' costs (:class:`_CostMixin`)."""


@functools.cache
def _maskable_cost_eval_callback() -> type:
    from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

    return type("MaskableCostEvalCallback", (_CostMixin, MaskableEvalCallback), {})


class SaveStatistics(BaseCallback):
    """Saves the training VecNormalize statistics to ``path`` when called.

    EvalCallback's ``callback_on_new_best``: ``best_model.vecnormalize.pkl`` is saved right
    after ``best_model.zip``, with the statistics that evaluation used (rl-zoo3's
    ``SaveVecNormalizeCallback`` saves to the ``vecnormalize.pkl`` the final model overwrites).
    """

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = Path(path)

    def _on_step(self) -> bool:
        vecnorm = self.model.get_vec_normalize_env()
        if vecnorm is not None:
            vecnorm.save(str(self.path))
        return True


class LearningCurve(BaseCallback):
    """EvalCallback's ``callback_after_eval``: a ``learning_curve.csv`` row (and, verbose, a line).

    Appended after every evaluation, so an interrupted run keeps its curve.
    """

    def __init__(self, path: Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.path = Path(path)
        self.best = -np.inf

    def _on_step(self) -> bool:
        parent: Any = self.parent
        rewards = np.asarray(parent.evaluations_results[-1], dtype=float)
        costs = np.asarray(getattr(parent, "episode_costs", []), dtype=float)
        row = {
            "timesteps": int(parent.evaluations_timesteps[-1]),
            "mean_reward": float(rewards.mean()),
            "std_reward": float(rewards.std()),
            "mean_cost": float(costs.mean()) if costs.size else float("nan"),
            "std_cost": float(costs.std()) if costs.size else float("nan"),
        }
        with open(self.path, "a", newline="") as fh:
            csv.DictWriter(fh, fieldnames=CURVE_FIELDS).writerow(row)
        best = row["mean_reward"] > self.best  # EvalCallback's rule for best_model.zip
        self.best = max(self.best, row["mean_reward"])
        if self.verbose >= 1:
            print(
                f"eval at {row['timesteps']} steps: mean cost {row['mean_cost']:.2f} "
                f"± {row['std_cost']:.2f} dB/step, reward {row['mean_reward']:.2f} ± "
                f"{row['std_reward']:.2f} over {rewards.size} held-out episodes"
                + (" (new best: best_model.zip)" if best else ""),
                flush=True,
            )
        return True


def training_callbacks(
    algo: str,
    eval_env: Any,
    settings: RunSettings,
    run_dir: Path,
    save_freq: int,
    verbose: int,
    eval_seed: int | None = None,
) -> list[Any]:
    """The evaluation callback (with its best-model statistics and curve) and checkpoints.

    ``eval_seed``: every evaluation replays the episodes of this seed (:class:`_CostMixin`).
    """
    from stable_baselines3.common.callbacks import CheckpointCallback

    out: list[Any] = []
    if settings.eval_freq > 0:
        best_stats = SaveStatistics(run_dir / "best_model.vecnormalize.pkl")
        cls = _maskable_cost_eval_callback() if algo == "maskable_ppo" else CostEvalCallback
        evaluation = cls(
            eval_env,
            callback_on_new_best=best_stats if settings.normalize else None,
            callback_after_eval=LearningCurve(run_dir / "learning_curve.csv", verbose),
            n_eval_episodes=settings.eval_episodes,
            eval_freq=max(settings.eval_freq // settings.n_envs, 1),
            best_model_save_path=str(run_dir),
            log_path=str(run_dir),
            deterministic=True,
            verbose=0,
        )
        evaluation.replay_seed = eval_seed
        out.append(evaluation)
    if save_freq > 0:
        out.append(
            CheckpointCallback(
                save_freq=max(save_freq // settings.n_envs, 1),
                save_path=str(run_dir),
                name_prefix="rl_model",
                save_vecnormalize=settings.normalize,
                verbose=min(verbose, 1),
            )
        )
    return out
