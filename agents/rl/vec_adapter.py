"""A :class:`~bot_env.envs.vector_env.BOTVectorEnv` as a stable-baselines3 ``VecEnv``.

``SB3VecEnv(BOTVectorEnv("scenario1", num_envs=64))`` gives the streams SB3's ``DummyVecEnv``
over N ``BOTEnv`` would give (same seeds, same actions: ``tests/agents/rl/test_vec_adapter.py``),
infos included (a list of N dicts, Python scalars for scalars).

Autoreset. Gymnasium's vector env resets a finished env on the *next* step; SB3 resets it in
the *same* step (the last observation in ``infos[i]["terminal_observation"]``). After a step
in which envs finished, the adapter resets exactly those at once
(``reset(options={"reset_mask": done})``, no seed: each continues its own generator, as
``DummyVecEnv`` does), so no transition crosses an episode boundary.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from bot_env.envs.vector_env import BOTVectorEnv
from bot_env.validation import fail


class SB3VecEnv(VecEnv):
    """SB3's ``VecEnv`` interface over a :class:`BOTVectorEnv` (same-step autoreset).

    Parameters
    ----------
    venv : BOTVectorEnv
        The vector env (N = ``venv.num_envs``); the adapter owns its resets.
    info_keys : sequence of str or None
        BOTEnv info keys to copy into each env's info dict: None (default) all of them, as
        ``DummyVecEnv`` over BOTEnvs gives; ``()`` none (only ``TimeLimit.truncated`` and
        ``terminal_observation``).
    """

    def __init__(self, venv: BOTVectorEnv, info_keys: Sequence[str] | None = None) -> None:
        if not isinstance(venv, BOTVectorEnv):
            raise fail("venv", venv, "a bot_env.envs.vector_env.BOTVectorEnv")
        self.venv = venv
        self.info_keys = None if info_keys is None else tuple(info_keys)
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> VecEnvObs:
        """Reset every env (with the seeds of :meth:`seed`, if set) and return the obs (N, D)."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, info = self.venv.reset(seed=seeds)
        self.reset_infos = self._split(info, range(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions (N,) of the next :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every env; finished envs are reset at once (SB3's same-step autoreset).

        Returns
        -------
        obs : np.ndarray, float32 (N, D)
            The next observation; for a finished env the first one of its new episode.
        rewards : np.ndarray, float32 (N,)
        dones : np.ndarray of bool, (N,)
            ``terminated | truncated``.
        infos : list of N dict
        """
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self.venv.step(actions)
        dones = terminated | truncated
        infos = self._split(info, range(self.num_envs))
        time_limit = (truncated & ~terminated).tolist()
        for i, item in enumerate(infos):
            item["TimeLimit.truncated"] = time_limit[i]
        finished = np.flatnonzero(dones)
        if finished.size:
            for i in finished.tolist():
                infos[i]["terminal_observation"] = obs[i].copy()
            new_obs, reset_info = self.venv.reset(options={"reset_mask": dones})
            obs[finished] = new_obs[finished]
            for i, item in zip(finished.tolist(), self._split(reset_info, finished), strict=True):
                self.reset_infos[i] = item
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Each env's attribute (see :meth:`BOTVectorEnv.get_attr`)."""
        values = self.venv.get_attr(attr_name)
        return [values[i] for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute shared by all envs (the vector env's); per-env values are not kept."""
        if list(self._get_indices(indices)) != list(range(self.num_envs)):
            raise fail("indices", indices, "None (all envs): the envs share their attributes")
        if attr_name.startswith("_") or not hasattr(self.venv, attr_name):
            raise AttributeError(f"SB3VecEnv: the vector env has no attribute {attr_name!r}")
        setattr(self.venv, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a per-env method: ``action_masks`` (MaskablePPO) or as ``BOTVectorEnv.call``."""
        values = self.venv.call(method_name, *method_args, **method_kwargs)
        return [values[i] for i in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """False for every env: the vector env's episodes are not ``gym.Wrapper``-wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Not supported: the vector env does not render."""
        raise NotImplementedError("SB3VecEnv: the vector env does not render")

    def action_masks(self) -> np.ndarray:
        """Feasible actions, bool (N, n_actions), for every env's next decision."""
        return self.venv.action_masks()

    # ------------------------------------------------------------------ internals
    def _split(self, info: dict[str, Any], rows: Iterable[int]) -> list[dict[str, Any]]:
        """Per-env info dicts (rows ``rows``) from a vectorized info."""
        keep = self.info_keys
        kept = {k: v for k, v in info.items() if k.startswith("_") or keep is None or k in keep}
        row = _column(kept)  # the masks ``_k`` stay: they say which rows have ``k``
        return [row(i) for i in rows]


def _column(value: Any) -> Any:
    """Row access to one vectorized info value: a list of Python scalars, an array, a dict."""
    if isinstance(value, dict):
        sub = {k: _column(v) for k, v in value.items() if not k.startswith("_")}
        masks = {k: value.get(f"_{k}") for k in sub}

        def row(i: int) -> dict[str, Any]:
            out: dict[str, Any] = {}
            for k, c in sub.items():
                mask = masks[k]
                if mask is None or mask[i]:
                    out[k] = c(i) if callable(c) else c[i]
            return out

        return row
    arr = np.asarray(value)
    if arr.ndim == 1:
        return arr.tolist()  # Python int/float/bool/None, as a single env's info holds them
    return arr
