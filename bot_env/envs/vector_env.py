"""N episodes of one scenario in lockstep, as array code: :class:`BOTVectorEnv`.

``gym.make_vec("bot_env/Scenario3-v0", num_envs=256, vectorization_mode="vector_entry_point")``
(or ``BOTVectorEnv("scenario3", num_envs=256)``) steps 256 episodes with one call per quantity
instead of 256 :class:`~bot_env.envs.bot_env.BOTEnv` calls: carrier moves, target trajectories,
detections, TL lookups, costs, masks and observations are arrays over the episodes, and the
TMA of every episode is one batched UKF (:mod:`bot_env.tma.bank`).

Exactness. Episode ``i`` is the episode ``BOTEnv.reset(seed=seed_i)`` would produce, bit for
bit (``tests/bot_env/envs/test_vector_env.py`` compares observations, rewards, flags and every
``info`` key with ``np.testing.assert_array_equal``). The model objects are BOTEnv's own (a
``BOTEnv`` built once supplies the scenario, world, mission, sensor and spaces). Where a
per-episode computation is vectorized, it performs the same float operations in the same
order as BOTEnv's scalar code:

* the random draws are each episode's own generator, in BOTEnv's order;
* target trajectories come from :meth:`NCVTargetModel.simulate`, called with a singleton axis
  per episode so that numpy runs the same matrix-vector product as for one episode;
* TL lookups and costs are a numba kernel: the range is Python's ``math.hypot`` (ported, as
  libm's ``hypot`` differs from it in the last bit), the lookup is
  :func:`bot_env.acoustics.kernels._bilinear` (the rule of :meth:`TLField.tl_point`), and the
  cost is :meth:`World.point_cost`'s sum in its order;
* detections, measurements, masks, beliefs and observations call the sensor's, geometry's,
  world's and cost's own numpy functions on arrays (elementwise ufuncs give the same result
  for one element as for many); ``log10`` and the heading's ``sin``/``cos`` use ``math`` as
  BOTEnv does;
* the TMA is the numba kernel of ``TMAConfig(kernel="numba")``, filter by filter, with the
  tracker's own repairs. The vector env always runs that kernel, whatever ``tma.kernel`` says:
  it is filterpy's filter to rounding (about 1e-11 of a standard deviation), so with TMA an
  episode equals a BOTEnv built with ``tma={"kernel": "numba"}`` bit for bit, and one with the
  default filterpy kernel to that rounding.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import njit

from bot_env.acoustics.cache import FieldCache
from bot_env.acoustics.field import FieldLookupError
from bot_env.acoustics.kernels import _bilinear
from bot_env.envs.bot_env import BOTEnv, NoFeasibleMove
from bot_env.envs.decision_view import DECISION_KEYS, OBSERVATION_KEY, DecisionView
from bot_env.scenario import Scenario
from bot_env.validation import as_int, fail

#: the numba port of ``math.hypot`` below is CPython 3.10/3.11's algorithm; on other versions
#: the ranges are computed with ``math.hypot`` itself (exact, a little slower)
PY_HYPOT_PORTED = (3, 10) <= sys.version_info[:2] < (3, 12)
#: ``sum()`` of floats is compensated from Python 3.12 on; the kernel's plain sum equals it for
#: one or two targets (the sum of two floats is correctly rounded either way)
PLAIN_SUM = sys.version_info[:2] < (3, 12)

# ----------------------------------------------------------------------------------------------
# numba kernels: ranges (Python's hypot), TL lookups and the stage cost
# ----------------------------------------------------------------------------------------------


@njit(cache=False)
def py_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` exactly as CPython 3.10/3.11 computes it (``vector_norm``).

    Why a port: :meth:`World.point_losses` takes the range with Python's ``math.hypot``, which
    is not libm's ``hypot`` (numpy's and numba's): the two differ in the last bit for about
    0.6 % of ranges, enough to change a TL value. This is CPython's algorithm (lossless power
    of two scaling, Veltkamp-Dekker squaring, compensated summation, a differential
    correction of the square root); ``tests/bot_env/envs/test_vector_env.py`` proves it equal
    to ``math.hypot`` on millions of inputs.
    """
    ax = abs(x)
    ay = abs(y)
    mx = 0.0
    if ax > mx:
        mx = ax
    if ay > mx:
        mx = ay
    if math.isinf(mx):
        return mx
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    if mx == 0.0:
        return mx
    max_e = math.frexp(mx)[1]
    t27 = 134217729.0  # 2**27 + 1, the Veltkamp splitting constant
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    frac3 = 0.0
    if max_e >= -1023:
        scale = math.ldexp(1.0, -max_e)
        for v in (ax, ay):
            u = v * scale
            t = u * t27
            hi = t - (t - u)
            lo = u - hi
            u = hi * hi
            old = csum
            csum += u
            frac1 += (old - csum) + u
            u = 2.0 * hi * lo
            old = csum
            csum += u
            frac2 += (old - csum) + u
            frac3 += lo * lo
        h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
        t = h * t27
        hi = t - (t - h)
        lo = h - hi
        u = -hi * hi
        old = csum
        csum += u
        frac1 += (old - csum) + u
        u = -2.0 * hi * lo
        old = csum
        csum += u
        frac2 += (old - csum) + u
        u = -lo * lo
        old = csum
        csum += u
        frac3 += (old - csum) + u
        u = csum - 1.0 + (frac1 + frac2 + frac3)
        return (h + u / (2.0 * h)) / scale
    for v in (ax, ay):  # subnormal maximum: divide by it instead of scaling
        u = v / mx
        u = u * u
        old = csum
        csum += u
        frac1 += (old - csum) + u
    return mx * math.sqrt(csum - 1.0 + frac1)


@njit(cache=False)
def ranges_kernel(carrier: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
    """Horizontal ranges (m, (n, K)) as :meth:`World.point_losses` takes them.

    ``math.hypot(tx - cx, ty - cy)`` for carriers (n, 3) and targets (n, K, 2), in m.
    """
    n, k = target_xy.shape[0], target_xy.shape[1]
    out = np.empty((n, k))
    for i in range(n):
        for j in range(k):
            out[i, j] = py_hypot(
                target_xy[i, j, 0] - carrier[i, 0], target_xy[i, j, 1] - carrier[i, 1]
            )
    return out


@njit(cache=False)
def losses_kernel(
    ranges: np.ndarray,
    depth: np.ndarray,
    cw_values: np.ndarray,
    cs_values: np.ndarray,
    grid: np.ndarray,
    cw_alpha: np.ndarray,
    cs_alpha: np.ndarray,
    weights: np.ndarray,
    hide: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """``C^W``, ``C^S`` and the stage cost of n states, as ``point_losses`` + ``point_cost``.

    Parameters
    ----------
    ranges : float64 (n, K)
        Carrier-target ranges (m).
    depth : float64 (n,)
        Carrier depths (m).
    cw_values, cs_values, grid, cw_alpha, cs_alpha, weights, hide
        The packed fields and cost of :meth:`World._packed_fields` (as for
        :func:`bot_env.acoustics.kernels.pair_costs_kernel`).

    Returns
    -------
    cw, cs : float64 (n, K)
        Losses (dB), by :meth:`TLField.tl_point`'s rule (``kernels._bilinear``).
    cost : float64 (n,)
        Stage cost (dB): ``0 + a_1 C^W_1 + a_2 C^W_2 ...`` or, with the hide factor,
        ``0 + a_1 C^W_1 f_1 + ...`` summed in :meth:`World.point_cost`'s order.
    finite : bool
        False when a range or depth is not finite (``tl_point`` raises then).
    """
    n, k = ranges.shape[0], ranges.shape[1]
    dr, dz, max_range, max_depth = grid[0], grid[1], grid[2], grid[3]
    cw = np.empty((n, k))
    cs = np.empty((n, k))
    cost = np.empty(n)
    finite = True
    for i in range(n):
        z = depth[i]
        if not math.isfinite(z):
            finite = False
        total = 0.0
        for j in range(k):
            r = abs(ranges[i, j])
            if not math.isfinite(r):
                finite = False
                r = 0.0
            w = _bilinear(cw_values, j, r, z, dr, dz, max_range, max_depth, cw_alpha)
            s = _bilinear(cs_values, j, r, z, dr, dz, max_range, max_depth, cs_alpha)
            cw[i, j] = w
            cs[i, j] = s
            if hide[0] > 0.0:
                f = min(1.0, max(hide[1], 1.0 + hide[3] * (s - hide[2])))
                total += weights[j] * w * f
            else:
                total += weights[j] * w
        cost[i] = total
    return cw, cs, cost, finite


# ----------------------------------------------------------------------------------------------
# the vector env
# ----------------------------------------------------------------------------------------------


class BOTVectorEnv(VectorEnv):
    """``num_envs`` episodes of one BOT scenario stepped together (Gymnasium ``VectorEnv``).

    Built like :class:`~bot_env.envs.bot_env.BOTEnv`: ``BOTVectorEnv(scenario="scenario1",
    num_envs=1, field_cache=None, **overrides)``; ``gym.make_vec(id, num_envs=N,
    vectorization_mode="vector_entry_point", **overrides)`` builds it for a registered id.

    Spaces: ``single_observation_space`` and ``single_action_space`` are BOTEnv's;
    ``observation_space`` is ``Box`` of shape (N, 4 + 9 K) (float32) and ``action_space``
    ``MultiDiscrete([n_actions] * N)``. With ``observation_features="planner"`` (as for BOTEnv:
    ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point",
    observation_features="planner")``) each row has BOTEnv's ``n_actions`` planner features
    appended, computed by BOTEnv's own batch function for all envs at once (a numba loop over
    the envs, each row independent of the others: BOTEnv's floats; see
    :mod:`bot_env.envs.features`).

    Autoreset: ``AutoresetMode.NEXT_STEP`` (``metadata["autoreset_mode"]``), the default of
    Gymnasium's ``SyncVectorEnv``: the step that ends an episode returns its last observation
    with ``terminated[i] = True``; the *next* step ignores ``actions[i]`` and resets env ``i``
    (no seed: it continues its own generator, as ``BOTEnv.reset()`` does), returning the new
    episode's first observation with reward 0, ``terminated[i] = truncated[i] = False`` and
    the reset's info. ``reset(options={"reset_mask": mask})`` resets only the envs where the
    bool (N,) ``mask`` is True, as ``SyncVectorEnv`` does.

    Seeds: ``reset(seed=s)`` seeds env i with ``s + i``; ``reset(seed=[s_0, ..., s_{N-1}])``
    one per env (None: continue that env's generator); ``reset()`` continues every env's
    generator (a random one the first time). Env i's generator is
    ``gymnasium.utils.seeding.np_random(s_i)``, as ``Env.reset(seed=s_i)`` makes it, and its
    draws are BOTEnv's, in BOTEnv's order, so episode i is ``BOTEnv.reset(seed=s_i)``'s.

    Actions: an integer array of shape (N,) (integer-valued floats are accepted, never
    truncated; bools are not); an infeasible action is replaced by the nearest feasible move
    (``ActionLattice.nearest_feasible``), flagged in ``info["action_replaced"]``, and warned
    about once per vector env. When an env has no feasible move it holds course as
    BOTEnv does (its mask row holds :meth:`bot_env.mission.Mission.holding_moves`,
    ``info["no_feasible_move"]`` is True for it, and a warning names it once per episode).

    Info: BOTEnv's keys, vectorized as ``SyncVectorEnv`` does: each value an array with a
    leading N axis (``info["action_mask"]`` is bool (N, n_actions), ``info["cost"]`` float64
    (N,), ``info["cost_terms"]`` a dict of (N, K) arrays), each key ``k`` with a bool (N,) mask
    ``info["_k"]`` of the envs that report it. ``requested_action`` and ``applied_action`` are
    int64 after a step and an object array of None after a reset (as BOTEnv's None); when
    some envs reset while others step (only after a partial reset) they are object arrays of
    ints and None (``SyncVectorEnv`` raises there when a stepped env precedes a reset one).

    TMA (scenarios 3-4): the batched numba UKF of :mod:`bot_env.tma.bank`, whatever
    ``tma.kernel`` says (see the module docstring).

    Parameters
    ----------
    scenario : str, Path, dict or Scenario
        As for BOTEnv.
    num_envs : int
        Number of episodes N (>= 1).
    render_mode : None
        A vector env does not render (render a BOTEnv of the same seed instead).
    field_cache : FieldCache, bool or None
        TL field cache, as for BOTEnv.
    observation_features : None or "planner"
        Extra observation entries, as for BOTEnv.
    **overrides
        Deep-merged into the scenario, as for BOTEnv.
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
        # one BOTEnv supplies the model objects (scenario, world, mission, sensor, spaces), so
        # that the vector env is built exactly as the single env is
        ref = BOTEnv(
            scenario,
            field_cache=field_cache,
            observation_features=observation_features,
            **overrides,
        )
        self.observation_features = ref.observation_features
        self._features = ref._features  # stateless: shared with the reference env
        self._ref = ref
        self.scenario = sc = ref.scenario
        self.world = ref.world
        self.mission = ref.mission
        self.lattice = ref.lattice
        self.sensor = ref.sensor
        self.n_targets = k = ref.n_targets
        self.num_envs = n
        self.render_mode = None
        self.metadata = dict(type(self).metadata)
        self.single_action_space = ref.action_space
        self.single_observation_space = ref.observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._obs_box: spaces.Box = ref._obs_box
        self._cse_offset = ref._cse_offset

        steps = sc.total_steps
        self._n_actions = self.lattice.n_actions
        self._obs_dim = int(self._obs_box.shape[0])
        self._t = np.zeros(n, dtype=np.int64)
        self._controlled = np.zeros(n, dtype=np.int64)
        self._carrier = np.zeros((n, 3))
        self._carrier_prev = np.zeros((n, 3))
        self._targets = np.zeros((n, steps + 1, k, 4))
        self._meas_noise = np.zeros((n, steps + 1, k, 2))
        self._detect_draws = np.zeros((n, steps + 1, k))
        self._mask = np.ones((n, self._n_actions), dtype=bool)
        self._obs = np.zeros((n, self._obs_dim), dtype=np.float32)
        self._autoreset = np.zeros(n, dtype=bool)
        self._started = np.zeros(n, dtype=bool)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._rng_seeds: list[int | None] = [None] * n
        self._all = np.arange(n)
        self._warned_clip = False
        self._warned_infeasible = False
        self._warned_no_move = np.zeros(n, dtype=bool)  # per env, per episode
        self._no_feasible_move = np.zeros(n, dtype=bool)
        self._view: dict[str, np.ndarray] = {}  # each env's latest decision keys (N leading)

        # static tables: the nominal course (mission), headings through math.sin/cos as in
        # BOTEnv._observation, each target's initial law (BOTEnv takes eigh at every reset:
        # the same deterministic call, taken once)
        self._nominal = self.mission.nominal
        self._sin_h = np.array(
            [math.sin(self.mission.nominal_heading(t)) for t in range(steps + 1)]
        )
        self._cos_h = np.array(
            [math.cos(self.mission.nominal_heading(t)) for t in range(steps + 1)]
        )
        self._laws = []
        for tgt in sc.targets:
            vals, vecs = np.linalg.eigh(tgt.initial_cov)
            self._laws.append((tgt.initial_mean, np.sqrt(np.clip(vals, 0, None)), vecs))
        self._depth_km = np.array([t.depth / 1000.0 for t in sc.targets])
        self._packed = self.world._packed_fields()
        #: the belief and observation are the true state (scenarios 1-2; a TMA, if any, runs)
        self._true_state = sc.state_source == "true"
        self._kernel_cost = PLAIN_SUM or k <= 2 or sc.cost.kind != "detection"
        #: the onboard TMA of every episode (a FilterBank of N episodes; None without TMA)
        self.tma: Any = None
        if sc.tma is not None:
            import dataclasses

            from bot_env.tma import FilterBank, TargetLaw

            self.tma = FilterBank(
                dataclasses.replace(sc.tma, kernel="numba"),
                sc.time_step,
                [t.model.sigma_eps for t in sc.targets],
                n,
                [TargetLaw.from_target(t) for t in sc.targets],
            )

    # ------------------------------------------------------------------ API
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all envs (or those of ``options["reset_mask"]``); see the class docstring.

        Returns
        -------
        obs : np.ndarray, float32 (N, 4 + 9 K)
            The first observation of each reset env (the others' latest observation).
        info : dict
            The reset envs' infos, vectorized (masks False for envs not reset).
        """
        seeds = self._seed_list(seed)
        idx = self._all if options is None else self._reset_rows(options)
        for i in idx.tolist():
            if seeds[i] is not None:
                self._rngs[i], self._rng_seeds[i] = seeding.np_random(seeds[i])
        info = self._vectorize(idx, self._start(idx))
        self._autoreset[idx] = False
        self._remember_view(idx, info)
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
        obs : np.ndarray, float32 (N, 4 + 9 K)
        rewards : np.ndarray, float64 (N,)
            ``-reward_scale * cost``; 0 for an env that reset.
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
        resetting = self._autoreset
        stepping = np.flatnonzero(~resetting)
        again = np.flatnonzero(resetting)
        info: dict[str, Any] | None = None
        if stepping.size:
            info = self._vectorize(stepping, self._step_rows(stepping, acts[stepping]))
            rewards[stepping] = -self.scenario.reward_scale * info["cost"][stepping]
            terminated[stepping] = self._controlled[stepping] >= self.scenario.horizon_steps
        if again.size:
            reset_info = self._vectorize(again, self._start(again))
            info = reset_info if info is None else _merge(info, reset_info, again)
        assert info is not None
        self._autoreset = terminated | truncated
        self._remember_view(self._all, info)
        return self._obs.copy(), rewards, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """Feasible actions for each env's next decision, bool (N, n_actions) (a copy).

        sb3-contrib's MaskablePPO convention, row i as ``BOTEnv.action_masks()`` of env i.
        """
        return self._mask.copy()

    def decision_view(self) -> DecisionView:
        """Every env's decision view, batched: each value with a leading N axis (read-only).

        Row ``i`` (``view.row(i)``, or ``call("decision_view")[i]``) is what
        ``BOTEnv.decision_view()`` gives for env i's latest reset or step: the decision keys
        of its info and its raw observation (see :mod:`bot_env.envs.decision_view`).
        """
        if not self._started.all():
            raise RuntimeError("decision_view() called before reset()")
        return DecisionView({**self._view, OBSERVATION_KEY: self._obs})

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

        ``np_random`` and ``np_random_seed`` are per env; ``action_space`` and
        ``observation_space`` are the single-env spaces; any other public attribute of the
        vector env (``scenario``, ``mission``, ``world``, ``lattice``, ``render_mode``, ...) is
        shared by all envs. Unknown names raise AttributeError.
        """
        n = self.num_envs
        if name == "np_random":
            return tuple(self._rng(i) for i in range(n))
        if name == "np_random_seed":
            return tuple(self.np_random_seed)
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

    # ------------------------------------------------------------ internals
    def _remember_view(self, rows: np.ndarray, info: dict[str, Any]) -> None:
        """Keep the decision keys of the vectorized ``info`` for envs ``rows`` (copies)."""
        for key in DECISION_KEYS:
            if key not in info:
                continue
            value = np.asarray(info[key])
            if key not in self._view:
                self._view[key] = np.zeros_like(value)
            self._view[key][rows] = value[rows]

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
        """``actions`` as int64 (N,), or a ConfigError naming the bad entry and the allowed."""
        n, a_max = self.num_envs, self._n_actions - 1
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

    # ---- one step of the envs `rows` ---------------------------------------------------------

    def _step_rows(self, rows: np.ndarray, requested: np.ndarray) -> dict[str, Any]:
        """Apply the (checked) actions of envs ``rows``, advance them and observe."""
        mask = self._mask[rows]
        applied = requested.copy()
        infeasible = np.flatnonzero(~mask[np.arange(rows.size), requested])
        for j in infeasible.tolist():
            choice = self.lattice.nearest_feasible(int(requested[j]), mask[j])
            if choice is None:  # pragma: no cover - a mask always has a move (holding_moves)
                raise NoFeasibleMove(f"BOTVectorEnv: env {int(rows[j])}: no move in its mask")
            applied[j] = choice
            if not self._warned_infeasible:
                r = int(requested[j])
                warnings.warn(
                    f"BOTVectorEnv: action {r} (move {self.lattice.offsets[r].tolist()} m) of "
                    f"env {int(rows[j])} is infeasible; applying the nearest feasible move "
                    f"{choice} instead (flagged in info['action_replaced']; this warning is "
                    "shown once per vector env)",
                    RuntimeWarning,
                    stacklevel=3,
                )
                self._warned_infeasible = True
        self._advance(rows, self.lattice.offsets[applied])
        self._controlled[rows] += 1
        info = self._observe(rows, requested, applied)
        assert info is not None
        ended = self._controlled[rows] >= self.scenario.horizon_steps
        new_mask = np.ones((rows.size, self._n_actions), dtype=bool)
        self._no_feasible_move[rows[ended]] = False
        live = np.flatnonzero(~ended)
        if live.size:
            new_mask[live] = self._compute_mask(rows[live])
        self._mask[rows] = new_mask
        info["action_mask"] = new_mask.copy()
        info["no_feasible_move"] = self._no_feasible_move[rows].copy()
        self._obs[rows] = self._observation(rows)
        return info

    def _start(self, rows: np.ndarray) -> dict[str, Any]:
        """New episodes in envs ``rows`` (their generators set): BOTEnv.reset's work."""
        sc = self.scenario
        k, steps = self.n_targets, sc.total_steps
        m = rows.size
        z0 = np.empty((m, k, 4))
        eps = np.empty((m, steps, k, 2))
        for j, i in enumerate(rows.tolist()):
            rng = self._rng(i)  # BOTEnv.reset's draws, in its order
            for q in range(k):
                z0[j, q] = rng.standard_normal(4)
            eps[j] = rng.standard_normal((steps, k, 2))
            self._meas_noise[i] = rng.standard_normal((steps + 1, k, 2))
            self._detect_draws[i] = rng.random((steps + 1, k))
        for q, tgt in enumerate(sc.targets):
            mean, scale, vecs = self._laws[q]
            # mean + vecs @ v for each env: a stack of matrix-vector products, numpy's path for
            # one env (a (m, 4) @ (4, 4) product would take another BLAS routine)
            w0 = mean + np.matmul(vecs, (scale * z0[:, q, :])[:, :, None])[:, :, 0]
            noise = np.ascontiguousarray(eps[:, :, q, :].transpose(1, 0, 2)[:, :, None, :])
            path = tgt.model.simulate(w0[:, None, :], noise)  # (steps + 1, m, 1, 4)
            self._targets[rows, :, q, :] = path[:, :, 0, :].transpose(1, 0, 2)
        self._carrier[rows] = sc.carrier.position
        self._carrier_prev[rows] = sc.carrier.position
        self._t[rows] = 0
        self._controlled[rows] = 0
        self._started[rows] = True
        self._warned_no_move[rows] = False
        if self.tma is not None:
            self.tma.reset(rows)
        info = self._observe(rows, None, None, want_info=sc.prefix_steps == 0)
        zero = np.zeros((m, 3))
        for p in range(sc.prefix_steps):
            self._advance(rows, zero)
            info = self._observe(rows, None, None, want_info=p == sc.prefix_steps - 1)
        assert info is not None
        self._mask[rows] = self._compute_mask(rows)
        info["action_mask"] = self._mask[rows].copy()
        info["no_feasible_move"] = self._no_feasible_move[rows].copy()
        self._obs[rows] = self._observation(rows)
        return info

    def _advance(self, rows: np.ndarray, moves: np.ndarray) -> None:
        t = self._t[rows]
        here = self._carrier[rows]
        self._carrier_prev[rows] = here
        self._carrier[rows] = here + self._nominal[t] + moves
        self._t[rows] = t + 1

    def _velocity(self, rows: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Carrier velocity (m/s, (n, 2)) at time t, as ``BOTEnv._carrier_velocity``."""
        dt = self.scenario.time_step
        v = (self._carrier[rows, :2] - self._carrier_prev[rows, :2]) / dt
        v[t == 0] = self._nominal[0, :2] / dt
        return v

    def _compute_mask(self, rows: np.ndarray) -> np.ndarray:
        """``Mission.decision_mask`` of envs ``rows`` (World.action_mask, broadcast).

        Rows without a feasible move get ``Mission.holding_moves`` (BOTEnv's own call) and
        are flagged in ``_no_feasible_move``; each env warns once per episode.
        """
        t = np.minimum(self._t[rows], self.scenario.total_steps - 1)
        masks = self.world.action_mask(
            self._carrier[rows][:, None, :], self._nominal[t][:, None, :]
        )
        none = ~masks.any(axis=1)
        self._no_feasible_move[rows] = none
        for j in np.flatnonzero(none).tolist():
            i = int(rows[j])
            position = self._carrier[i]
            masks[j] = self.mission.holding_moves(position, int(self._t[i]))
            if not self._warned_no_move[i]:
                warnings.warn(
                    f"BOTVectorEnv: env {i}: no feasible move at time index {int(self._t[i])} "
                    f"(carrier at {position.tolist()} m): the nominal course leaves the "
                    "operating limits; holding course with the moves that stay closest to them "
                    "(info['action_mask'], info['no_feasible_move']; warned once per episode "
                    "of each env)",
                    RuntimeWarning,
                    stacklevel=4,
                )
                self._warned_no_move[i] = True
        return masks

    def _losses(self, carrier: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, ...]:
        """``C^W``, ``C^S`` (n, K) and the cost (n,), as World.point_losses / point_cost."""
        target_xy = np.ascontiguousarray(states[:, :, [0, 2]])
        carrier = np.ascontiguousarray(carrier)
        if self._packed is None:  # fields on different grids, or no reciprocity: BOTEnv's code
            n, k = target_xy.shape[:2]
            cw, cs, cost = np.empty((n, k)), np.empty((n, k)), np.empty(n)
            for i in range(n):
                w, s = self.world.point_losses(carrier[i], target_xy[i])
                cw[i], cs[i], cost[i] = w, s, self.world.point_cost(w, s)
            return cw, cs, cost
        if PY_HYPOT_PORTED:
            ranges = ranges_kernel(carrier, target_xy)
        else:  # Python's own hypot (see PY_HYPOT_PORTED)
            dx = (target_xy[:, :, 0] - carrier[:, None, 0]).ravel().tolist()
            dy = (target_xy[:, :, 1] - carrier[:, None, 1]).ravel().tolist()
            ranges = np.array(list(map(math.hypot, dx, dy))).reshape(target_xy.shape[:2])
        cw, cs, cost, finite = losses_kernel(ranges, carrier[:, 2].copy(), *self._packed)
        if not finite:
            raise FieldLookupError("TLField.tl_point: range_m and depth_m must be finite")
        if not self._kernel_cost:  # 3+ targets on Python >= 3.12: sum() is compensated there
            cost = np.array(
                [self.world.point_cost(w, s) for w, s in zip(cw.tolist(), cs.tolist(), strict=True)]
            )
        return cw, cs, cost

    def _measurements(
        self, c_xy: np.ndarray, c_v: np.ndarray, states: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Bearings and frequencies (n, K) of every target (the env uses the detected ones)."""
        return self.sensor.measure_rows(c_xy, c_v, states, noise)

    def _observe(
        self,
        rows: np.ndarray,
        requested: np.ndarray | None,
        applied: np.ndarray | None,
        want_info: bool = True,
    ) -> dict[str, Any] | None:
        """BOTEnv._observe for envs ``rows`` at their present time (updates the TMA)."""
        sc = self.scenario
        n, k = rows.size, self.n_targets
        t = self._t[rows]
        carrier = self._carrier[rows]
        states = self._targets[rows, t]
        cw, cs, cost = self._losses(carrier, states)
        c_xy, c_v = carrier[:, :2], self._velocity(rows, t)
        se = self.sensor.signal_excess(cw)
        detected = np.broadcast_to(
            self.sensor.detect(se, self._detect_draws[rows, t]), (n, k)
        ).copy()
        repaired = reinitialized = np.zeros(n, dtype=bool)
        if self.tma is not None:
            repaired, reinitialized = self._update_tma(rows, t, states, c_xy, c_v, detected)
        if not want_info:
            return None
        cse = self._cse_offset - cs
        terms: dict[str, Any] = {"C_W": cw, "C_S": cs}
        if sc.cost.kind == "detect_and_hide":
            terms["hide_factor"] = sc.cost.hide(cs)
        mean, cov, known = self._belief(rows, states)
        if requested is None:
            none = np.full(n, None, dtype=object)
            replaced, req, app = np.zeros(n, dtype=bool), none, none.copy()
        else:
            assert applied is not None
            replaced, req, app = requested != applied, requested.copy(), applied.copy()
        info: dict[str, Any] = {
            "time_s": t * sc.time_step,
            "time_index": t.copy(),
            "step": self._controlled[rows].copy(),
            "steps_remaining": sc.horizon_steps - self._controlled[rows],
            "cost": cost,
            "cost_terms": terms,
            "carrier_position": carrier.copy(),
            "belief_mean": mean,
            "belief_cov": cov,
            "belief_known": known,
            "signal_excess": se,
            "counter_signal_excess": cse,
            "detected": detected,
            "counter_detected": cse > 0.0,
            "action_replaced": replaced,
            "requested_action": req,
            "applied_action": app,
        }
        if self.tma is not None:
            tr = self.tma
            init = tr.initialized[rows]
            info["tma_mean"] = np.where(init[..., None], tr.mean[rows], np.nan)
            info["tma_cov"] = np.where(init[..., None, None], tr.cov[rows], np.nan)
            info["tma_initialized"] = init.copy()
            info["tma_repaired"] = repaired
            info["tma_reinitialized"] = reinitialized
            info["tma_reinitializations"] = tr.reinitializations[rows].copy()
        return info

    def _update_tma(
        self,
        rows: np.ndarray,
        t: np.ndarray,
        states: np.ndarray,
        c_xy: np.ndarray,
        c_v: np.ndarray,
        detected: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """BOTEnv._update_tma for envs ``rows``: new tracks, then predict/update the others.

        Returns (n,) bools: a covariance was repaired, a track was re-initialised.
        """
        tr = self.tma
        assert tr is not None
        n = rows.size
        was = tr.initialized[rows].copy()
        new = ~was & detected
        stepped = was & (t > 0)[:, None]
        repaired = np.zeros(n, dtype=bool)
        reinitialized = np.zeros(n, dtype=bool)
        if not (new.any() or stepped.any()):
            return repaired, reinitialized
        bearing_, freq = self._measurements(c_xy, c_v, states, self._meas_noise[rows, t])
        if new.any():
            ii, kk = np.nonzero(new)
            rows_new = tr.filter_index(rows[ii], kk)
            tr.initialize(rows_new, c_xy[ii], bearing_[ii, kk], freq[ii, kk], t[ii], c_v[ii])
        if stepped.any():
            ii, kk = np.nonzero(stepped)
            z = np.stack([bearing_[ii, kk], freq[ii, kk]], axis=1)
            car = np.concatenate([c_xy[ii], c_v[ii]], axis=1)
            rep, fired = tr.step(tr.filter_index(rows[ii], kk), detected[ii, kk], z, car)
            repaired[ii[rep]] = True
            reinitialized[ii[fired]] = True
        return repaired, reinitialized

    def _belief(
        self, rows: np.ndarray, states: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """BOTEnv._belief for envs ``rows``: mean (n, K, 4), cov (n, K, 4, 4), known (n, K)."""
        n, k = rows.size, self.n_targets
        if self._true_state:
            return states.copy(), np.zeros((n, k, 4, 4)), np.ones((n, k), dtype=bool)
        tr = self.tma
        assert tr is not None  # state_source "tma" requires a tma section
        init = tr.initialized[rows]
        mean = np.where(init[..., None], tr.mean[rows, :, :4], 0.0)
        eye = np.broadcast_to(np.eye(4), (n, k, 4, 4))
        cov = np.where(init[..., None, None], tr.cov[rows, :, :4, :4], eye)
        return mean, cov, init.copy()

    def _observation(self, rows: np.ndarray) -> np.ndarray:
        """BOTEnv._observation for envs ``rows``, float32 (n, obs_dim), clipped to the box."""
        sc = self.scenario
        n = rows.size
        t = self._t[rows]
        carrier = self._carrier[rows]
        c_v = self._velocity(rows, t)
        obs = np.zeros((n, self._obs_dim))
        obs[:, 0] = carrier[:, 2] / 1000.0
        obs[:, 1] = self._sin_h[t]
        obs[:, 2] = self._cos_h[t]
        obs[:, 3] = (sc.horizon_steps - self._controlled[rows]) / sc.horizon_steps
        tr = self.tma
        for q in range(self.n_targets):
            col = 4 + 9 * q
            obs[:, col + 4] = self._depth_km[q]
            if self._true_state:
                s = self._targets[rows, t, q]
                known = np.ones(n, dtype=bool)
            else:
                assert tr is not None
                known = tr.initialized[rows, q]
                s = tr.mean[rows, q]
                cov = tr.cov[rows, q]
                sx = np.sqrt(np.maximum(cov[:, 0, 0], 1.0))
                sy = np.sqrt(np.maximum(cov[:, 2, 2], 1.0))
                rho = np.minimum(1.0, np.maximum(-1.0, cov[:, 0, 2] / (sx * sy)))
                # math.log10 as BOTEnv (numpy's log10 may differ from libm's in the last bit)
                obs[:, col + 5] = np.where(known, [math.log10(v) for v in sx.tolist()], 0.0)
                obs[:, col + 6] = np.where(known, [math.log10(v) for v in sy.tolist()], 0.0)
                obs[:, col + 7] = np.where(known, rho, 0.0)
            obs[:, col + 0] = np.where(known, (s[:, 0] - carrier[:, 0]) / 1000.0, 0.0)
            obs[:, col + 1] = np.where(known, (s[:, 2] - carrier[:, 1]) / 1000.0, 0.0)
            obs[:, col + 2] = np.where(known, s[:, 1] - c_v[:, 0], 0.0)
            obs[:, col + 3] = np.where(known, s[:, 3] - c_v[:, 1], 0.0)
            obs[:, col + 8] = known
        if self._features is not None:
            # BOTEnv's own function, for all rows in one batch (each row computed apart from
            # the others, so as BOTEnv's batch of one); the belief is BOTEnv._belief's
            mean, cov, known_k = self._belief(rows, self._targets[rows, t])
            obs[:, 4 + 9 * self.n_targets :] = self._features.features(
                carrier, t, self._mask[rows], mean, cov, known_k
            )
        out = obs.astype(np.float32)
        clipped = np.clip(out, self._obs_box.low, self._obs_box.high)
        if not np.array_equal(clipped, out):
            if not self._warned_clip:
                bad = np.flatnonzero((clipped != out).any(axis=0)).tolist()
                warnings.warn(
                    "BOTVectorEnv: observation outside its documented bounds (a diverged "
                    f"estimate?) at indices {bad}; clipped to the bounds (info keeps the raw "
                    "values; warned once per vector env)",
                    RuntimeWarning,
                    stacklevel=4,
                )
                self._warned_clip = True
            out = clipped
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
            if full:
                mask = np.ones(n, dtype=bool)
            else:
                mask = np.zeros(n, dtype=bool)
                mask[rows] = True
            out[f"_{key}"] = mask
        return out

    def close_extras(self, **kwargs: Any) -> None:
        """Close the BOTEnv that supplied the model objects (no sub-processes to stop)."""
        self._ref.close()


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


__all__ = ["BOTVectorEnv", "losses_kernel", "py_hypot", "ranges_kernel"]
