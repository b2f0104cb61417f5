"""The onboard TMA of many episodes: :class:`FilterBank`, M Unscented Kalman filters as arrays.

Filter ``i K + k`` tracks target ``k`` of episode ``i``. A track starts from a first
measurement and the mission brief's prior; it predicts and updates in one kernel call for all
filters (:mod:`bot_env.tma.ukf_kernel`, or :mod:`bot_env.tma.ukf_filterpy`); a result that fails
the acceptance test is repaired (:mod:`bot_env.tma.repair`), so no NaN leaves the bank. A track
that trips the divergence test (``TMAConfig.nis_window``; docs/benchmarks.md) restarts from a
fit of its latest measurements (:func:`bot_env.tma.recovery.fit_window`), else from the prior at
the latest bearing. The bookkeeping is numba too, one call for all filters.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numba import njit

from bot_env.tma.config import TMAConfig
from bot_env.tma.model import (
    STATE_DIM,
    check_sigma_spread,
    filter_process_noise,
    measurement_covariance,
    nis_threshold,
    process_model,
    sigma_lambda,
    sigma_weights,
)
from bot_env.tma.priors import TargetLaw, check_law, initial_state, range_prior, velocity_prior
from bot_env.tma.repair import default_covariance, fallback_covariance, repaired_covariance
from bot_env.tma.ukf_filterpy import FilterpyUKF
from bot_env.tma.ukf_kernel import (
    INPUT_NOT_PD,
    OK,
    OUTPUT_NOT_FINITE,
    OUTPUT_NOT_PD,
    RAISED,
    NumbaUKF,
    has_sigma_points,
)
from bot_env.validation import as_float, fail

Array = np.ndarray


def _process_noise(sigma_eps: float | None) -> float | None:
    return None if sigma_eps is None else as_float(sigma_eps, "sigma_eps", ge=0, unit="m/s^2")


def _rows(filters: Any) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(filters, dtype=np.int64).reshape(-1))


@njit(cache=True)
def store_rows(rows, x_new, p_new, x, p, good_x, good_p):
    """``x[rows] = good_x[rows] = x_new`` and likewise for the covariances (in place)."""
    for j in range(rows.shape[0]):
        f = rows[j]
        x[f] = x_new[j]
        good_x[f] = x_new[j]
        p[f] = p_new[j]
        good_p[f] = p_new[j]


@njit(cache=True)
def remember_rows(rows, z, carrier, step_index, buf_z, buf_c, buf_k, n_buf):
    """Push each filter's measurement (m, 2) and carrier (m, 4) into its window (oldest out)."""
    b = buf_k.shape[1]
    for j in range(rows.shape[0]):
        f = rows[j]
        for i in range(b - 1):
            buf_z[f, i, 0] = buf_z[f, i + 1, 0]
            buf_z[f, i, 1] = buf_z[f, i + 1, 1]
            for c in range(4):
                buf_c[f, i, c] = buf_c[f, i + 1, c]
            buf_k[f, i] = buf_k[f, i + 1]
        buf_z[f, b - 1, 0] = z[j, 0]
        buf_z[f, b - 1, 1] = z[j, 1]
        for c in range(4):
            buf_c[f, b - 1, c] = carrier[j, c]
        buf_k[f, b - 1] = step_index[f]
        n_buf[f] = min(n_buf[f] + 1, b)


@njit(cache=True)
def divergence_rows(rows, nis, window, n_nis, threshold):
    """Add each update's NIS to its window; True where the window sum exceeds ``threshold``.

    A non-finite NIS is left out; a filter is tested once its window is full since the track
    (re)started (``n_nis`` counts the updates). ``window`` (M, W), W > 0.
    """
    w = window.shape[1]
    fired = np.zeros(rows.shape[0], dtype=np.bool_)
    for j in range(rows.shape[0]):
        if not math.isfinite(nis[j]):
            continue
        f = rows[j]
        for i in range(w - 1):
            window[f, i] = window[f, i + 1]
        window[f, w - 1] = nis[j]
        n_nis[f] += 1
        total = 0.0
        for i in range(w):  # oldest first
            total += window[f, i]
        fired[j] = n_nis[f] >= w and total > threshold
    return fired


class FilterBank:
    """M = N K TMA filters of N episodes with K targets (see the module docstring).

    The estimates and counts are the properties :attr:`mean`, :attr:`cov`, :attr:`initialized`,
    :attr:`repairs` and :attr:`reinitializations`.

    Parameters
    ----------
    config, dt : TMAConfig, float
        The filter's settings and the time step of a predict (s).
    sigma_eps : sequence of float or None, length K
        Each target's acceleration noise (m/s^2), used where ``config.sigma_eps`` is None.
    n_envs : int
        Number of episodes N.
    laws : sequence of TargetLaw or None, length K, optional
        Each target's initial law (the mission brief); required by ``"auto"`` priors.

    Attributes
    ----------
    step_index, last_nis : np.ndarray, shape (M,)
        Per filter, time steps since the target law's time 0 (int64: the env's time index) and
        the last update's normalised innovation squared (NaN if not computed).
    """

    def __init__(
        self,
        config: TMAConfig,
        dt: float,
        sigma_eps: Sequence[float | None],
        n_envs: int,
        laws: Sequence[TargetLaw | None] | None = None,
    ) -> None:
        self.config = config
        self.dt = as_float(dt, "tma.dt", gt=0, unit="s")
        self.n_envs = int(n_envs)
        self.n_targets = k = len(sigma_eps)
        self.laws = [None] * k if laws is None else list(laws)
        if len(self.laws) != k:
            raise fail("laws", f"{len(self.laws)} laws", f"one per target: {k}")
        for law in self.laws:
            check_law(config, law)
        check_sigma_spread(config)
        noise = [_process_noise(s) for s in sigma_eps]
        #: process noise of each target's filter (m/s^2): the config's, else the target's
        self.sigma_eps = [filter_process_noise(config, s) for s in noise]
        models = [process_model(config, self.dt, s) for s in noise]
        transition = models[0][0]
        q = np.stack([m[1] for m in models])
        self.lam = sigma_lambda(config)
        r_cov = measurement_covariance(config)
        self.kernel: NumbaUKF | FilterpyUKF
        if config.kernel == "filterpy":
            self.kernel = FilterpyUKF(config, self.dt, transition, q, r_cov, self.lam)
        else:
            wm, wc = sigma_weights(config)
            self.kernel = NumbaUKF(transition, q, r_cov, config.sound_speed, wm, wc, self.lam)
        #: the divergence test's threshold on a window sum of NIS (inf when the test is off)
        self.nis_threshold = nis_threshold(config)
        m = self.n_envs * k
        self._x = np.zeros((m, STATE_DIM))
        self._p = np.zeros((m, STATE_DIM, STATE_DIM))
        self._good_x = np.zeros((m, STATE_DIM))
        self._good_p = np.zeros((m, STATE_DIM, STATE_DIM))
        self._init = np.zeros(m, dtype=bool)
        self._repairs = np.zeros(m, dtype=np.int64)
        self._reinits = np.zeros(m, dtype=np.int64)
        self.step_index = np.zeros(m, dtype=np.int64)
        self.last_nis = np.full(m, math.nan)
        self._prior_range_std = np.zeros(m)  # range spread (m) of each track's prior
        w, b = config.nis_window, config.reinit_window
        self._nis = np.zeros((m, w))
        self._n_nis = np.zeros(m, dtype=np.int64)
        self._buf_z = np.zeros((m, b, 2))
        self._buf_c = np.zeros((m, b, 4))
        self._buf_k = np.zeros((m, b), dtype=np.int64)
        self._n_buf = np.zeros(m, dtype=np.int64)
        self._q_index = np.tile(np.arange(k, dtype=np.int64), self.n_envs)

    @property
    def mean(self) -> Array:
        """Estimates (x, vx, y, vy, f0) (m, m/s, Hz), shape (N, K, 5) (a view: do not write)."""
        return self._x.reshape(self.n_envs, self.n_targets, STATE_DIM)

    @property
    def cov(self) -> Array:
        """Covariances, shape (N, K, 5, 5) (a view: do not write)."""
        return self._p.reshape(self.n_envs, self.n_targets, STATE_DIM, STATE_DIM)

    @property
    def initialized(self) -> Array:
        """Which tracks exist (measured or set), shape (N, K) (a view: do not write)."""
        return self._init.reshape(self.n_envs, self.n_targets)

    @property
    def repairs(self) -> Array:
        """Repaired predicts and updates since construction, (N, K) (a view: do not write)."""
        return self._repairs.reshape(self.n_envs, self.n_targets)

    @property
    def reinitializations(self) -> Array:
        """Re-initialisations since each episode's reset, shape (N, K) (a view: do not write)."""
        return self._reinits.reshape(self.n_envs, self.n_targets)

    @property
    def prior_range_std(self) -> Array:
        """Range spread (m) of each track's prior, shape (M,) (0: none; a view: do not write)."""
        return self._prior_range_std

    def filter_index(self, envs: Any, targets: Any) -> Array:
        """Flat filter rows ``env K + target`` (int64, the broadcast shape)."""
        return np.asarray(envs, dtype=np.int64) * self.n_targets + np.asarray(
            targets, dtype=np.int64
        )

    def reset(self, envs: Any) -> None:
        """Forget the tracks of episodes ``envs`` (int, shape (n,)): new episodes start."""
        envs = np.asarray(envs, dtype=np.int64).reshape(-1)
        rows = self.filter_index(envs[:, None], np.arange(self.n_targets)[None, :]).ravel()
        self._init[rows] = False
        self._reinits[rows] = 0

    def initialize(
        self,
        filters: Any,
        carrier_xy: Array,
        bearing: Array,
        frequency: Array,
        steps: Array | None = None,
        carrier_vxy: Array | None = None,
    ) -> None:
        """Start tracks from first measurements and the prior (:func:`initial_state`).

        Parameters
        ----------
        filters : array_like of int, shape (m,)
            Flat filter rows (see :meth:`filter_index`).
        carrier_xy, carrier_vxy : np.ndarray, shape (m, 2) (the velocity optional)
            Carrier position (m) and velocity (m/s) at the measurement; with the velocity, the
            measurements join the re-initialisation window.
        bearing, frequency : np.ndarray, shape (m,)
            The measurements (rad clockwise from north, Hz).
        steps : np.ndarray of int, shape (m,), optional
            Time steps since the target law's time 0 (default 0), for ``"auto"`` priors.
        """
        rows = _rows(filters)
        cxy = np.asarray(carrier_xy, dtype=float).reshape(rows.size, 2)
        b = np.asarray(bearing, dtype=float).reshape(rows.size)
        f = np.asarray(frequency, dtype=float).reshape(rows.size)
        self._check_finite("initialize: measurement", np.column_stack([b, f]), rows)
        self._check_finite("initialize: carrier_xy", cxy, rows)
        when = np.zeros(rows.size, dtype=np.int64) if steps is None else np.asarray(steps)
        for j, g in enumerate(rows.tolist()):
            k, law = int(when[j]), self.laws[g % self.n_targets]
            r0, sr = range_prior(self.config, law, k, cxy[j])
            v = velocity_prior(self.config, law, k)
            x, p = initial_state(self.config, cxy[j], float(b[j]), float(f[j]), r0, sr, v)
            self.step_index[g] = k
            self._prior_range_std[g] = sr
            self._x[g], self._p[g] = x, p
            self._good_x[g], self._good_p[g] = x, p
            self._init[g] = True
        self._n_nis[rows] = 0
        self._n_buf[rows] = 0
        if carrier_vxy is not None and rows.size:
            car = np.concatenate([cxy, np.asarray(carrier_vxy, dtype=float).reshape(-1, 2)], 1)
            self._check_finite("initialize: carrier_vxy", car, rows)
            self._remember(rows, np.column_stack([b, f]), car)

    def set_state(self, filters: Any, mean: Array, cov: Array, steps: Array | None = None) -> None:
        """Overwrite estimates (checkpoints, tests): the divergence test restarts with them.

        A covariance without sigma points is repaired (and counted) by the next predict or
        update; it does not replace the last good state (the repairs' fallback).

        Parameters
        ----------
        filters : array_like of int, shape (m,)
        mean, cov : np.ndarray, shapes (m, 5), (m, 5, 5)
            Finite states and covariances.
        steps : np.ndarray of int, shape (m,), optional
            The filters' step counts (time index); by default they are kept.
        """
        rows = _rows(filters)
        x = np.array(mean, dtype=float).reshape(rows.size, STATE_DIM)
        p = np.array(cov, dtype=float).reshape(rows.size, STATE_DIM, STATE_DIM)
        self._check_finite("set_state: mean", x, rows)
        self._check_finite("set_state: cov", p.reshape(rows.size, -1), rows)
        if steps is not None:
            self.step_index[rows] = np.asarray(steps, dtype=np.int64)
        for j, g in enumerate(rows.tolist()):
            sym = 0.5 * (p[j] + p[j].T)
            if has_sigma_points(sym, self.lam):
                self._good_x[g], self._good_p[g] = x[j], sym
            elif not self._init[g]:
                self._good_x[g], self._good_p[g] = x[j], self._default_cov(g)
        self._x[rows], self._p[rows] = x, p
        self._n_nis[rows] = 0
        self._init[rows] = True

    def start_from(self, filters: Any, mean: Array, cov: Array, steps: Array) -> None:
        """:meth:`set_state` of tracks with no history (the planner's branches).

        No prior, empty windows, no re-initialisation counted; ``steps`` (int, (m,)): time index.
        """
        rows = _rows(filters)
        self._init[rows] = False
        self._reinits[rows] = 0
        self._prior_range_std[rows] = 0.0
        self._n_buf[rows] = 0
        self.set_state(rows, mean, cov, steps)

    def predict(self, filters: Any) -> Array:
        """Advance the estimates of ``filters`` by ``dt``; returns which were repaired (m,)."""
        return self._predict(_rows(filters))

    def update(self, filters: Any, z: Array, carrier: Array) -> tuple[Array, Array]:
        """Correct the estimates of ``filters`` with one measurement each.

        Parameters
        ----------
        filters : array_like of int, shape (m,)
        z, carrier : np.ndarray, shapes (m, 2), (m, 4)
            Measured bearing (rad) and frequency (Hz); carrier (x, y, vx, vy) then (m, m/s).

        Returns
        -------
        repaired, reinitialized : np.ndarray of bool, shape (m,)
            The update was repaired; the divergence test restarted the track.
        """
        rows = _rows(filters)
        z = np.ascontiguousarray(z, dtype=float).reshape(rows.size, 2)
        carrier = np.ascontiguousarray(carrier, dtype=float).reshape(rows.size, 4)
        return self._update(rows, z, carrier)

    def step(self, filters: Any, measured: Array, z: Array, carrier: Array) -> tuple[Array, Array]:
        """One time step of existing tracks: predict all, then update those with a measurement.

        Parameters
        ----------
        filters : array_like of int, shape (m,)
            Rows of initialised filters.
        measured : np.ndarray of bool, shape (m,)
            Which of them have a measurement at the end of the step.
        z, carrier : np.ndarray, shapes (m, 2), (m, 4)
            As for :meth:`update` (``z`` read where ``measured``), at the end of the step.

        Returns
        -------
        repaired, reinitialized : np.ndarray of bool, shape (m,)
            The step's predict or update was repaired; its update restarted the track.
        """
        rows = _rows(filters)
        repaired = self._predict(rows)
        measured = np.asarray(measured, dtype=bool)
        z = np.ascontiguousarray(z, dtype=float).reshape(rows.size, 2)
        carrier = np.ascontiguousarray(carrier, dtype=float).reshape(rows.size, 4)
        if measured.all():
            rep, fired = self._update(rows, z, carrier)
            return repaired | rep, fired
        reinitialized = np.zeros(rows.size, dtype=bool)
        sel = np.flatnonzero(measured)
        if sel.size:
            rep, fired = self._update(rows[sel], z[sel], carrier[sel])
            repaired[sel] |= rep
            reinitialized[sel] = fired
        return repaired, reinitialized

    def _predict(self, rows: Array) -> Array:
        self.step_index[rows] += 1
        x, p, status = self.kernel.predict_rows(self._x, self._p, rows, self._q_index)
        repaired = status != OK
        if status.any():  # OK is 0
            for j in np.flatnonzero(repaired).tolist():
                g = int(rows[j])

                def again(x0: Array, p0: Array, g: int = g) -> tuple[Array, Array, int, float]:
                    one = np.zeros(1, dtype=np.int64)
                    q = self._q_index[[g]]
                    xo, po, st = self.kernel.predict_rows(x0[None], p0[None], one, q)
                    return xo[0], po[0], int(st[0]), math.nan

                x[j], p[j], _ = self._repair(g, x[j], p[j], int(status[j]), math.nan, again)
        self._accept(rows, x, p, repaired)
        return repaired

    def _update(self, rows: Array, z: Array, carrier: Array) -> tuple[Array, Array]:
        """:meth:`update` of checked rows with contiguous ``z`` (m, 2), ``carrier`` (m, 4)."""
        if not (np.isfinite(z).all() and np.isfinite(carrier).all()):
            self._check_finite("update: measurement", z, rows)
            self._check_finite("update: carrier", carrier, rows)
        x, p, status, nis = self.kernel.update_rows(
            self._x, self._p, rows, z, carrier, self._q_index
        )
        repaired = status != OK
        if status.any():  # OK is 0
            for j in np.flatnonzero(repaired).tolist():
                g = int(rows[j])

                def again(
                    x0: Array, p0: Array, g: int = g, j: int = j
                ) -> tuple[Array, Array, int, float]:
                    one = np.zeros(1, dtype=np.int64)
                    xo, po, st, n = self.kernel.update_rows(
                        x0[None], p0[None], one, z[[j]], carrier[[j]], self._q_index[[g]]
                    )
                    return xo[0], po[0], int(st[0]), float(n[0])

                x[j], p[j], nis[j] = self._repair(g, x[j], p[j], int(status[j]), nis[j], again)
        self._accept(rows, x, p, repaired)
        self.last_nis[rows] = nis
        self._remember(rows, z, carrier)
        fired = self._test_divergence(rows, nis)
        if fired.any():
            for g in rows[fired].tolist():
                self._reinitialize_one(g)
        return repaired, fired

    def _repair(
        self,
        g: int,
        x: Array,
        p: Array,
        status: int,
        nis: float,
        again: Callable[[Array, Array], tuple[Array, Array, int, float]],
    ) -> tuple[Array, Array, float]:
        """Filter ``g``'s result repaired (a bad input first, then the step computed ``again``)."""
        if status == INPUT_NOT_PD:
            p0 = self._repaired(g, self._p[g])
            self._p[g] = p0
            x, p, status, nis = again(self._x[g], p0)
            if status == INPUT_NOT_PD:  # cannot happen after a repair; keep the state
                x, p, status = self._x[g].copy(), p0, OK
        if status in (OUTPUT_NOT_FINITE, RAISED):
            if np.all(np.isfinite(x)):
                p = self._repaired(g, p)
            else:
                x, p = self._good_x[g].copy(), self._fallback_cov(g)
        elif status == OUTPUT_NOT_PD:
            p = self._repaired(g, p)
        return x, p, nis

    def _accept(self, rows: Array, x: Array, p: Array, repaired: Array) -> None:
        store_rows(rows, x, p, self._x, self._p, self._good_x, self._good_p)
        self._repairs[rows] += repaired

    def _repaired(self, g: int, p: Array) -> Array:
        return repaired_covariance(p, self._good_p[g], self.lam, lambda: self._default_cov(g))

    def _fallback_cov(self, g: int) -> Array:
        return fallback_covariance(self._good_p[g], self.lam, lambda: self._default_cov(g))

    def _default_cov(self, g: int) -> Array:
        law = self.laws[g % self.n_targets]
        return default_covariance(
            self.config, law, float(self._prior_range_std[g]), int(self.step_index[g])
        )

    def _remember(self, rows: Array, z: Array, carrier: Array) -> None:
        remember_rows(
            rows, z, carrier, self.step_index, self._buf_z, self._buf_c, self._buf_k, self._n_buf
        )

    def _test_divergence(self, rows: Array, nis: Array) -> Array:
        if self.config.nis_window == 0:
            return np.zeros(rows.size, dtype=bool)
        return divergence_rows(rows, nis, self._nis, self._n_nis, self.nis_threshold)

    def _reinitialize_one(self, g: int) -> None:
        """Restart filter ``g`` from its re-initialisation window (no-op when empty)."""
        from bot_env.tma.recovery import fit_window

        n = int(self._n_buf[g])
        if n == 0:
            return
        cfg, law, step = self.config, self.laws[g % self.n_targets], int(self.step_index[g])
        z, c, k = self._buf_z[g, -n:].copy(), self._buf_c[g, -n:].copy(), self._buf_k[g, -n:].copy()
        r0, sr = range_prior(cfg, law, step, c[-1, :2])
        v = velocity_prior(cfg, law, step)
        v_fit = v if cfg.auto_velocity else None
        fit = fit_window(
            cfg, self.dt, z, c, k, (r0, sr), guess=self._x[g].copy(), velocity_prior=v_fit
        )
        if fit is not None and has_sigma_points(fit.cov, self.lam):
            x, p = fit.mean, fit.cov
        else:  # the prior at the latest bearing
            x, p = initial_state(cfg, c[-1, :2], float(z[-1, 0]), float(z[-1, 1]), r0, sr, v)
        self._prior_range_std[g] = sr
        self._x[g], self._p[g] = x, p
        self._good_x[g], self._good_p[g] = x, p
        self._n_nis[g] = 0
        self._reinits[g] += 1

    @staticmethod
    def _check_finite(name: str, values: Array, rows: Array) -> None:
        if np.isfinite(values).all():
            return
        bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
        if bad.size:
            j = int(bad[0])
            raise ValueError(
                f"FilterBank.{name}: filter {int(rows[j])} got {values[j].tolist()}; "
                "allowed: finite numbers"
            )


__all__ = ["FilterBank"]
