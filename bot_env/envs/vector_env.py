"""N episodes of one scenario in lockstep, behind Gymnasium's ``VectorEnv``: :class:`BOTVectorEnv`.

Gymnasium's vector layer (seeding, NEXT_STEP autoreset, action checks, spaces, batched infos,
``call``/``get_attr``) over the simulation core (:class:`bot_env.sim.core.Simulator`) of N
episodes; no physics of its own. Episode ``i`` is ``BOTEnv.reset(seed=seed_i)``'s, bit for bit.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from bot_env.acoustics.cache import FieldCache
from bot_env.envs.bot_env import load_mission
from bot_env.envs.decision_view import OBSERVATION_KEY, DecisionView
from bot_env.envs.info import batched_info
from bot_env.scenario import Scenario
from bot_env.sim.core import Simulator
from bot_env.sim.features import check_observation_features
from bot_env.sim.state import Outcome
from bot_env.validation import as_int, fail


class BOTVectorEnv(VectorEnv):
    """``num_envs`` episodes of one BOT scenario stepped together (Gymnasium ``VectorEnv``).

    Built like :class:`~bot_env.envs.bot_env.BOTEnv`, or by ``gym.make_vec(id, num_envs=N,
    vectorization_mode="vector_entry_point", **overrides)``.

    Spaces: the ``single_*`` spaces are BOTEnv's; ``observation_space`` is ``Box`` of shape
    (N, obs_dim) (float32) and ``action_space`` ``MultiDiscrete([n_actions] * N)``.

    Autoreset: ``AutoresetMode.NEXT_STEP``, as ``SyncVectorEnv``: the step after the one that
    ends an episode ignores ``actions[i]`` and resets env ``i`` (continuing its generator),
    returning the new episode's first observation with reward 0, ``terminated[i] =
    truncated[i] = False`` and the reset's info. ``reset(options={"reset_mask": mask})``
    resets only the envs where the bool (N,) ``mask`` is True.

    Seeds: ``reset(seed=s)`` seeds env i with ``s + i``; ``reset(seed=[s_0, ..., s_{N-1}])``
    one per env (None: continue that env's generator); ``reset()`` continues every env's
    generator (a random one the first time), as ``Env.reset`` does; episode i is then
    ``BOTEnv.reset(seed=s_i)``'s.

    Actions: an integer array of shape (N,) (integer-valued floats are accepted, never
    truncated; bools are not); infeasible actions and envs with no feasible move are handled
    as BOTEnv does (the replacement is warned about once per vector env).

    Info: BOTEnv's keys, vectorized as ``SyncVectorEnv`` does: each value with a leading N
    axis (``cost_terms`` a dict of them), each key ``k`` with a bool (N,) mask ``info["_k"]``
    of the envs that report it. ``requested_action`` and ``applied_action`` are int64 after a
    step, an object array of None after a reset, and of ints and None when some envs reset
    while others step (where ``SyncVectorEnv`` can raise).

    Parameters
    ----------
    scenario, field_cache, observation_features, **overrides
        As for BOTEnv.
    num_envs : int
        Number of episodes N (>= 1).
    render_mode : None
        A vector env does not render (render a BOTEnv of the same seed instead).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    autoreset_mode = AutoresetMode.NEXT_STEP

    def __init__(
        self,
        scenario: str | Path | dict[str, Any] | Scenario = "scenario1",
        num_envs: int = 1,
        render_mode: str | None = None,
        field_cache: FieldCache | bool | None = None,
        observation_features: str | None = None,
        **overrides: Any,
    ) -> None:
        n = as_int(num_envs, "num_envs", ge=1)
        if render_mode is not None:
            raise fail("render_mode", render_mode, "None (render a BOTEnv of the same seed)")
        self.observation_features = check_observation_features(observation_features)
        self.mission = load_mission(scenario, overrides, field_cache)
        self.scenario = self.mission.scenario
        self.world = self.mission.world
        self.lattice = self.scenario.carrier.lattice
        self.n_targets = self.scenario.n_targets
        self.sim = Simulator(self.mission, n, self.observation_features)
        self.sensor = self.sim.sensor
        self.num_envs = n
        self.render_mode = None
        self.metadata = dict(type(self).metadata)
        self.single_action_space = spaces.Discrete(self.lattice.n_actions)
        self.single_observation_space = self.sim.observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._obs = np.zeros((n, int(self.single_observation_space.shape[0])), dtype=np.float32)
        self._autoreset = np.zeros(n, dtype=bool)
        self._started = np.zeros(n, dtype=bool)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._rng_seeds: list[int | None] = [None] * n
        self._all = np.arange(n)
        self._warned_clip = False
        self._warned_infeasible = False
        self._warned_no_move = np.zeros(n, dtype=bool)  # per env, per episode

    @property
    def tma(self) -> Any:
        """The onboard TMA of every episode: a FilterBank of N episodes (None without TMA)."""
        return self.sim.tma

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all envs (or those of ``options["reset_mask"]``); see the class docstring.

        Returns the observations, float32 (N, obs_dim) (the latest one of an env not reset), and
        the reset envs' infos, vectorized (masks False for the others).
        """
        seeds = self._seed_list(seed)
        idx = self._all if options is None else self._reset_rows(options)
        for i in idx.tolist():
            if seeds[i] is not None:
                self._rngs[i], self._rng_seeds[i] = seeding.np_random(seeds[i])
        info = self._start(idx)
        self._autoreset[idx] = False
        return self._obs.copy(), info

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One decision step of every env (NEXT_STEP autoreset: see the class docstring).

        Parameters
        ----------
        actions : array_like of int, shape (N,)
            An action index per env (ignored for an env that resets in this step).

        Returns
        -------
        obs, rewards : np.ndarray, float32 (N, obs_dim), float64 (N,)
            Rewards ``-reward_scale * cost``; 0 for an env that reset.
        terminated, truncated : np.ndarray of bool, (N,)
            ``truncated`` is always False (as BOTEnv).
        info : dict
            Vectorized infos (see the class docstring).
        """
        if not self._started.all():
            raise RuntimeError("step() called before reset()")
        acts = self._check_actions(actions)
        n = self.num_envs
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        stepping = np.flatnonzero(~self._autoreset)
        again = np.flatnonzero(self._autoreset)
        info: dict[str, Any] | None = None
        if stepping.size:
            out = self.sim.step(stepping, acts[stepping])
            self._warn_replaced(out)
            info = self._reply(stepping, out)
            rewards[stepping] = -self.scenario.reward_scale * info["cost"][stepping]
            controlled = self.sim.state.controlled[stepping]
            terminated[stepping] = controlled >= self.scenario.horizon_steps
        if again.size:
            reset_info = self._start(again)
            info = reset_info if info is None else _merge(info, reset_info, again)
        assert info is not None
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """Each env's ``BOTEnv.action_masks()``, bool (N, n_actions) (a copy)."""
        return self.sim.state.mask.copy()

    def decision_view(self) -> DecisionView:
        """Every env's decision view, batched (N leading, read-only): ``view.row(i)`` is env i's."""
        if not self._started.all():
            raise RuntimeError("decision_view() called before reset()")
        return DecisionView({**self.sim.decision_keys(self._all), OBSERVATION_KEY: self._obs})

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """A sub-env method or attribute per env, as ``SyncVectorEnv.call``.

        Per-env methods: ``action_masks`` (row i of :meth:`action_masks`) and
        ``decision_view`` (row i of :meth:`decision_view`). An attribute that is not callable
        is returned as :meth:`get_attr` does.
        """
        if name in ("action_masks", "decision_view"):
            if args or kwargs:
                raise fail(f"call({name!r})", (args, kwargs), "no arguments")
            if name == "action_masks":
                return tuple(self.action_masks())
            view = self.decision_view()
            return tuple(view.row(i) for i in range(self.num_envs))
        values = self.get_attr(name)
        if values and callable(values[0]):
            raise AttributeError(
                f"BOTVectorEnv.call: {name!r} is not a per-env method of the vector env; "
                "allowed: 'action_masks', 'decision_view', or an attribute (see get_attr)"
            )
        return values

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """An attribute of each sub-env, as ``SyncVectorEnv.get_attr`` (a tuple of N values).

        ``np_random`` and ``np_random_seed`` are per env, the spaces the single env's; any other
        public attribute (``scenario``, ``mission``, ...) is shared. Unknown: AttributeError.
        """
        n = self.num_envs
        if name in ("np_random", "np_random_seed"):
            return getattr(self, name)
        if name == "action_space":
            return (self.single_action_space,) * n
        if name == "observation_space":
            return (self.single_observation_space,) * n
        if name.startswith("_") or not hasattr(self, name):
            raise AttributeError(f"BOTVectorEnv: no attribute {name!r} to get per env")
        return (getattr(self, name),) * n

    @property  # type: ignore[misc]  # a tuple per env, as SyncVectorEnv (no setter)
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        """Each env's generator (tuple of N), as ``SyncVectorEnv.np_random``."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:  # type: ignore[override]
        """Each env's seed (tuple of N; the random one if it was never seeded)."""
        for i in range(self.num_envs):
            self._rng(i)
        return tuple(self._rng_seeds)

    def _start(self, rows: np.ndarray) -> dict[str, Any]:
        """New episodes in envs ``rows`` (their generators set); their vectorized info."""
        self._started[rows] = True
        self._warned_no_move[rows] = False
        out = self.sim.reset(rows, [self._rng(i) for i in rows.tolist()])
        return self._reply(rows, out)

    def _reply(self, rows: np.ndarray, out: Outcome) -> dict[str, Any]:
        """Observations of envs ``rows`` into the batch, their info vectorized; warnings."""
        belief = self.sim.belief(rows)
        info = batched_info(self.sim, out, belief)
        obs, bad = self.sim.observation(rows, belief)
        self._obs[rows] = obs
        if bad and not self._warned_clip:
            warnings.warn(
                "BOTVectorEnv: observation outside its documented bounds (a diverged "
                f"estimate?) at indices {bad}; clipped to the bounds (info keeps the raw "
                "values; warned once per vector env)",
                RuntimeWarning,
                stacklevel=4,
            )
            self._warned_clip = True
        for j in np.flatnonzero(info["no_feasible_move"]).tolist():
            i = int(rows[j])
            if not self._warned_no_move[i]:
                warnings.warn(
                    f"BOTVectorEnv: env {i}: no feasible move at time index "
                    f"{int(info['time_index'][j])} (carrier at "
                    f"{info['carrier_position'][j].tolist()} m): the nominal course leaves the "
                    "operating limits; holding course with the moves that stay closest to them "
                    "(info['action_mask'], info['no_feasible_move']; warned once per episode "
                    "of each env)",
                    RuntimeWarning,
                    stacklevel=4,
                )
                self._warned_no_move[i] = True
        return self._vectorize(rows, info)

    def _warn_replaced(self, out: Outcome) -> None:
        """Warn (once per vector env) that an infeasible action was replaced."""
        replaced = np.flatnonzero(out.replaced)
        if not replaced.size or self._warned_infeasible:
            return
        assert out.requested is not None and out.applied is not None
        j = int(replaced[0])
        r, choice = int(out.requested[j]), int(out.applied[j])
        warnings.warn(
            f"BOTVectorEnv: action {r} (move {self.lattice.offsets[r].tolist()} m) of "
            f"env {int(out.rows[j])} is infeasible; applying the nearest feasible move "
            f"{choice} instead (flagged in info['action_replaced']; this warning is "
            "shown once per vector env)",
            RuntimeWarning,
            stacklevel=3,
        )
        self._warned_infeasible = True

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:  # as Env.np_random: a random seed on first use
            rng, self._rng_seeds[i] = seeding.np_random()
            self._rngs[i] = rng
        return rng

    def _seed_list(self, seed: Any) -> list[int | None]:
        n = self.num_envs
        allowed = (
            f"None, a non-negative integer (env i gets seed + i), or a list of {n} "
            "non-negative integers or None"
        )

        def one(s: Any) -> int | None:
            if s is None:
                return None
            if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0:
                raise fail("seed", seed, allowed)
            return int(s)

        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            base = one(seed)
            assert base is not None
            return [base + i for i in range(n)]
        if not isinstance(seed, (list, tuple, np.ndarray)) or len(seed) != n:
            raise fail("seed", seed, allowed)
        return [one(s) for s in seed]

    def _reset_rows(self, options: dict[str, Any]) -> np.ndarray:
        if not isinstance(options, dict):
            raise fail("options", options, "None or a dict")
        if "reset_mask" not in options:
            return self._all
        mask = options["reset_mask"]
        n = self.num_envs
        allowed = f"a bool numpy array of shape ({n},) with at least one True"
        if (
            not isinstance(mask, np.ndarray)
            or mask.dtype != np.bool_
            or mask.shape != (n,)
            or not mask.any()
        ):
            raise fail("options['reset_mask']", mask, allowed)
        return np.flatnonzero(mask)

    def _check_actions(self, actions: Any) -> np.ndarray:
        """``actions`` as int64 (N,), or a ConfigError naming the bad entry."""
        n, a_max = self.num_envs, self.lattice.n_actions - 1
        a = np.asarray(actions)
        if a.shape != (n,):
            raise fail(
                "actions", f"an array of shape {a.shape}", f"shape ({n},): one index per env"
            )
        if a.dtype.kind not in "iuf":
            raise fail(
                "actions",
                f"dtype {a.dtype}",
                f"integer action indices in [0, {a_max}] (integers, or integer-valued floats; "
                "not bool)",
            )
        if a.dtype.kind == "f":
            bad = np.flatnonzero(~(np.isfinite(a) & (a == np.floor(a))))
            if bad.size:
                i = int(bad[0])
                raise fail(
                    f"actions[{i}]",
                    a[i].item(),
                    f"an integer in [0, {a_max}] (integer-valued; never truncated)",
                )
        out = a.astype(np.int64)
        bad = np.flatnonzero((out < 0) | (out > a_max) | (a < 0) | (a > a_max))
        if bad.size:
            i = int(bad[0])
            raise fail(f"actions[{i}]", a[i].item(), f"an integer in [0, {a_max}]")
        return out

    def _vectorize(self, rows: np.ndarray, info: dict[str, Any]) -> dict[str, Any]:
        """Rows ``rows`` of ``info`` (n leading) as SyncVectorEnv's: N leading, ``_key`` masks."""
        n = self.num_envs
        full = rows.size == n
        out: dict[str, Any] = {}
        for key, value in info.items():
            if isinstance(value, dict):
                out[key] = self._vectorize(rows, value)
            elif full:
                out[key] = value
            else:
                if value.dtype == object:
                    arr = np.full((n, *value.shape[1:]), None, dtype=object)
                else:
                    arr = np.zeros((n, *value.shape[1:]), dtype=value.dtype)
                arr[rows] = value
                out[key] = arr
            mask = np.zeros(n, dtype=bool)
            mask[rows] = True
            out[f"_{key}"] = mask
        return out

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to stop (no sub-processes)."""


def _merge(a: dict[str, Any], b: dict[str, Any], rows: np.ndarray) -> dict[str, Any]:
    """Vectorized info ``a`` with the rows ``rows`` taken from ``b`` (same keys)."""
    out: dict[str, Any] = {}
    for key, va in a.items():
        vb = b[key]
        if isinstance(va, dict):
            out[key] = _merge(va, vb, rows)
        elif key.startswith("_"):
            out[key] = va | vb
        else:
            if va.dtype != vb.dtype:  # int actions of stepped envs, None of reset ones
                va = va.astype(object)
            merged = va.copy()
            merged[rows] = vb[rows]
            out[key] = merged
    return out


__all__ = ["BOTVectorEnv"]
