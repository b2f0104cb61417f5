"""The TMA filter of many episodes at once: a batched UKF and the :class:`BatchedTracker`.

The vector env (:class:`bot_env.envs.vector_env.BOTVectorEnv`) tracks ``K`` targets in each of
``N`` episodes, ``M = N K`` filters. Stepping them one :class:`~bot_env.tma.TargetTracker` at a
time costs a Python call, a numba dispatch and about twenty small arrays per filter and step;
here one numba call runs the predict (or the update) of every filter that needs it, in
scratch buffers allocated once per call.

Exactness. :func:`predict_batch` and :func:`update_batch` are the loops of
:func:`bot_env.tma.numba_kernel.ukf_predict` and :func:`~bot_env.tma.numba_kernel.ukf_update`
written into preallocated buffers: the same float operations in the same order (each
accumulation, each product, the symmetrisation and its Cholesky test), calling that module's
own ``cholesky_upper``, ``measurement``, ``wrap`` and NumPy's ``inv``. Why a second copy of
the loops: calling the per-filter kernels from the batch loop is also exact but twice as slow
(their temporaries cost as much as the arithmetic). The results are bit-identical to
``TargetTracker(kernel="numba")``: ``tests/bot_env/envs/test_vector_env.py`` proves it on
random states (every status included) and on whole episodes, and compares the batch with
filterpy's ``UnscentedKalmanFilter`` (the reference, still the single env's default) to
rounding, as ``tests/bot_env/tma/test_tma.py`` does for the numba kernel.

Divergence. Each update's normalised innovation squared comes out of the kernel
(:func:`bot_env.tma.numba_kernel.nis_of`, the per-filter kernel's number); the batch keeps
each filter's NIS window and measurement window as arrays and runs the tracker's test
(:meth:`TargetTracker.test_divergence`: the same shift, the same sum in the same order, the
same threshold) on all filters at once. A filter whose test fires is re-initialised by its
``TargetTracker`` (:meth:`TargetTracker.reinitialize`), as a repair is.

Repairs. A predict or update whose status is not OK (a covariance without a Cholesky factor,
a non-finite result, a singular innovation covariance) is rare; for such a filter the
:class:`BatchedTracker` hands the pre-step state to a ``TargetTracker`` of the same target and
lets *its* predict or update recompute the step and repair it
(:meth:`TargetTracker._advance`), then takes its state back. The repair logic therefore exists
once, in :mod:`bot_env.tma.tracker`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np

from bot_env.tma.config import TMAConfig
from bot_env.tma.numba_kernel import (
    INPUT_NOT_PD,
    OK,
    OUTPUT_NOT_FINITE,
    OUTPUT_NOT_PD,
    cholesky_upper,
    measurement,
    nis_of,
    wrap,
)
from bot_env.tma.tracker import (
    STATE_DIM,
    TargetLaw,
    TargetTracker,
    initial_state,
    range_prior,
    velocity_prior,
)

#: status of an update whose kernel raised (``np.linalg.inv`` of a singular innovation
#: covariance): the host reruns it through a ``TargetTracker``, which maps a ``LinAlgError``
#: to a repaired, non-finite result exactly as the single env does
RAISED = -1


@numba.njit(cache=False)
def _sigma_points(
    x: np.ndarray, p: np.ndarray, lam: float, sig: np.ndarray, scaled: np.ndarray, u: np.ndarray
) -> bool:
    """``numba_kernel.sigma_points`` into buffers (``scaled``, ``u``: (n, n) scratch)."""
    n = x.shape[0]
    c = n + lam
    for a in range(n):
        for b in range(n):
            scaled[a, b] = c * p[a, b]
    if not cholesky_upper(scaled, u):
        return False
    for j in range(n):
        sig[0, j] = x[j]
    for k in range(n):
        for j in range(n):
            sig[k + 1, j] = x[j] + u[k, j]
            sig[n + k + 1, j] = x[j] - u[k, j]
    return True


@numba.njit(cache=False)
def _symmetrise_and_check(
    x: np.ndarray, p: np.ndarray, lam: float, ps: np.ndarray, scaled: np.ndarray, u: np.ndarray
) -> int:
    """``numba_kernel._symmetrise_and_check`` into buffers: ``ps = 0.5 (p + p^T)``, status."""
    n = x.shape[0]
    for a in range(n):
        for b in range(n):
            ps[a, b] = 0.5 * (p[a, b] + p[b, a])
    for a in range(n):
        if not math.isfinite(x[a]):
            return OUTPUT_NOT_FINITE
        for b in range(n):
            if not math.isfinite(ps[a, b]):
                return OUTPUT_NOT_FINITE
    c = n + lam
    for a in range(n):
        for b in range(n):
            scaled[a, b] = c * ps[a, b]
    if not cholesky_upper(scaled, u):
        return OUTPUT_NOT_PD
    return OK


@numba.njit(cache=False)
def predict_batch(
    x: np.ndarray,
    p: np.ndarray,
    good_x: np.ndarray,
    good_p: np.ndarray,
    filters: np.ndarray,
    q_index: np.ndarray,
    transition: np.ndarray,
    q: np.ndarray,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
) -> np.ndarray:
    """UKF predictions of the filters ``filters`` of a batch, in place (``ukf_predict``'s math).

    Parameters
    ----------
    x : np.ndarray, shape (M, 5)
        Means (x, vx, y, vy, f0) of all M filters (m, m/s, Hz); rows of ``filters`` whose
        status is OK are overwritten with the prediction.
    p : np.ndarray, shape (M, 5, 5)
        Covariances, likewise (the symmetrised prediction).
    good_x, good_p : np.ndarray, shapes (M, 5) and (M, 5, 5)
        The last accepted states (the repair fallback); set to the prediction where OK.
    filters : np.ndarray of int64, shape (m,)
        Rows to predict.
    q_index : np.ndarray of int64, shape (M,)
        Row of ``q`` (the filter's target) for each filter.
    transition : np.ndarray, shape (5, 5)
        F of the TMA process model.
    q : np.ndarray, shape (K, 5, 5)
        Process noise covariance of each target's filter.
    wm, wc : np.ndarray, shape (11,)
        Sigma-point mean and covariance weights.
    lam : float
        Sigma-point lambda.

    Returns
    -------
    np.ndarray of int64, shape (m,)
        The status of each prediction (``bot_env.tma.numba_kernel.OK`` etc.); rows whose
        status is not OK are left unchanged for the host to repair.
    """
    n = x.shape[1]
    m = 2 * n + 1
    status = np.empty(filters.size, dtype=np.int64)
    sig = np.empty((m, n))
    sf = np.empty((m, n))
    xm = np.empty(n)
    pn = np.empty((n, n))
    ps = np.empty((n, n))
    scaled = np.empty((n, n))
    u = np.empty((n, n))
    for j in range(filters.size):
        f = filters[j]
        xf = x[f]
        pf = p[f]
        if not _sigma_points(xf, pf, lam, sig, scaled, u):
            status[j] = INPUT_NOT_PD
            continue
        for i in range(m):
            for r in range(n):
                acc = 0.0
                for c in range(n):
                    acc += transition[r, c] * sig[i, c]
                sf[i, r] = acc
        for r in range(n):
            xm[r] = 0.0
        for i in range(m):
            for r in range(n):
                xm[r] += wm[i] * sf[i, r]
        qf = q[q_index[f]]
        for r in range(n):
            for c in range(n):
                pn[r, c] = qf[r, c]
        for i in range(m):
            for r in range(n):
                dr = sf[i, r] - xm[r]
                for c in range(n):
                    pn[r, c] += wc[i] * dr * (sf[i, c] - xm[c])
        st = _symmetrise_and_check(xm, pn, lam, ps, scaled, u)
        status[j] = st
        if st == OK:
            for r in range(n):
                xf[r] = xm[r]
                good_x[f, r] = xm[r]
                for c in range(n):
                    pf[r, c] = ps[r, c]
                    good_p[f, r, c] = ps[r, c]
    return status


def update_batch(
    x: np.ndarray,
    p: np.ndarray,
    good_x: np.ndarray,
    good_p: np.ndarray,
    filters: np.ndarray,
    z: np.ndarray,
    carrier: np.ndarray,
    r_cov: np.ndarray,
    sound_speed: float,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
    nis: np.ndarray | None = None,
) -> np.ndarray:
    """UKF updates of the filters ``filters``, one measurement each, in place (``ukf_update``).

    Parameters and result as :func:`_update_batch`; ``nis`` (float, shape (m,)), if given,
    receives each update's normalised innovation squared (``ukf_update_nis``'s, NaN where
    the status is :data:`~bot_env.tma.numba_kernel.INPUT_NOT_PD` or :data:`RAISED`).
    """
    out = np.empty(filters.size) if nis is None else nis
    return _update_batch(
        x, p, good_x, good_p, filters, z, carrier, r_cov, sound_speed, wm, wc, lam, out
    )


@numba.njit(cache=False)
def _update_batch(
    x: np.ndarray,
    p: np.ndarray,
    good_x: np.ndarray,
    good_p: np.ndarray,
    filters: np.ndarray,
    z: np.ndarray,
    carrier: np.ndarray,
    r_cov: np.ndarray,
    sound_speed: float,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
    nis: np.ndarray,
) -> np.ndarray:
    """UKF updates of the filters ``filters``, one measurement each, in place (``ukf_update``).

    Parameters
    ----------
    x, p, good_x, good_p : np.ndarray
        As in :func:`predict_batch`.
    filters : np.ndarray of int64, shape (m,)
        Rows to update.
    z : np.ndarray, shape (m, 2)
        Measured bearing (rad) and frequency (Hz) for each of them.
    carrier : np.ndarray, shape (m, 4)
        Carrier (x, y, vx, vy) at the measurement time (m, m/s).
    r_cov : np.ndarray, shape (2, 2)
        Measurement noise covariance R.
    sound_speed : float
        c (m/s).
    wm, wc : np.ndarray, shape (11,)
        Sigma-point weights.
    lam : float
        Sigma-point lambda.
    nis : np.ndarray, shape (m,)
        Output: the NIS of each update (``numba_kernel.nis_of``), NaN where not computed.

    Returns
    -------
    np.ndarray of int64, shape (m,)
        Status of each update, :data:`RAISED` where ``inv(S)`` raised (singular ``S``).
    """
    n = x.shape[1]
    m = 2 * n + 1
    status = np.empty(filters.size, dtype=np.int64)
    sig = np.empty((m, n))
    sh = np.empty((m, 2))
    h = np.empty(2)
    s_cov = np.empty((2, 2))
    pxz = np.empty((n, 2))
    dz = np.empty(2)
    gain = np.empty((n, 2))
    skt = np.empty((2, n))
    xn = np.empty(n)
    pn = np.empty((n, n))
    ps = np.empty((n, n))
    scaled = np.empty((n, n))
    u = np.empty((n, n))
    for j in range(filters.size):
        f = filters[j]
        xf = x[f]
        pf = p[f]
        nis[j] = math.nan
        if not _sigma_points(xf, pf, lam, sig, scaled, u):
            status[j] = INPUT_NOT_PD
            continue
        car = carrier[j]
        for i in range(m):
            measurement(sig[i], car, sound_speed, h)
            sh[i, 0] = h[0]
            sh[i, 1] = h[1]
        # circular mean of the bearing, plain mean of the frequency
        s_sin = 0.0
        s_cos = 0.0
        f_mean = 0.0
        for i in range(m):
            s_sin += wm[i] * math.sin(sh[i, 0])
            s_cos += wm[i] * math.cos(sh[i, 0])
            f_mean += wm[i] * sh[i, 1]
        zp0 = wrap(math.atan2(s_sin, s_cos))
        zp1 = f_mean
        for a in range(2):
            for b in range(2):
                s_cov[a, b] = r_cov[a, b]
        for a in range(n):
            pxz[a, 0] = 0.0
            pxz[a, 1] = 0.0
        for i in range(m):
            dz[0] = wrap(sh[i, 0] - zp0)
            dz[1] = sh[i, 1] - zp1
            for a in range(2):
                for b in range(2):
                    s_cov[a, b] += wc[i] * dz[a] * dz[b]
            for a in range(n):
                dx = sig[i, a] - xf[a]
                for b in range(2):
                    pxz[a, b] += wc[i] * dx * dz[b]
        try:
            si = np.linalg.inv(s_cov)
        except Exception:  # numba catches no exception class; inv() raises LinAlgError here
            status[j] = RAISED
            continue
        y0 = wrap(z[j, 0] - zp0)
        y1 = z[j, 1] - zp1
        nis[j] = nis_of(y0, y1, si)
        for a in range(n):
            for b in range(2):
                gain[a, b] = pxz[a, 0] * si[0, b] + pxz[a, 1] * si[1, b]
        # P - K (S K^T), in filterpy's order of products
        for a in range(2):
            for b in range(n):
                skt[a, b] = s_cov[a, 0] * gain[b, 0] + s_cov[a, 1] * gain[b, 1]
        for a in range(n):
            xn[a] = xf[a]
            for b in range(n):
                pn[a, b] = pf[a, b]
        for a in range(n):
            xn[a] += gain[a, 0] * y0 + gain[a, 1] * y1
            for b in range(n):
                pn[a, b] -= gain[a, 0] * skt[0, b] + gain[a, 1] * skt[1, b]
        st = _symmetrise_and_check(xn, pn, lam, ps, scaled, u)
        status[j] = st
        if st == OK:
            for r in range(n):
                xf[r] = xn[r]
                good_x[f, r] = xn[r]
                for c in range(n):
                    pf[r, c] = ps[r, c]
                    good_p[f, r, c] = ps[r, c]
    return status


class BatchedTracker:
    """The onboard TMA of ``n_envs`` episodes with ``K`` targets each: ``M = n_envs K`` UKFs.

    Filter ``i K + k`` tracks target ``k`` of episode ``i``. Each behaves exactly as a
    :class:`~bot_env.tma.TargetTracker` with ``kernel="numba"`` built with the same config,
    time step and target process noise (bit-identical means, covariances and repair counts).

    Parameters
    ----------
    config : TMAConfig
        The scenario's TMA settings; its ``kernel`` is ignored (this is the numba kernel).
    dt : float
        Time step of a predict (s).
    sigma_eps : sequence of float or None, length K
        Each target's acceleration noise (m/s^2), as given to ``TargetTracker``.
    n_envs : int
        Number of episodes N.
    laws : sequence of TargetLaw or None, length K, optional
        Each target's initial law, as given to ``TargetTracker`` (required with
        ``prior_range_m: auto`` or ``prior_velocity: auto``).

    Attributes
    ----------
    mean : np.ndarray, shape (N, K, 5)
        Estimates (x, vx, y, vy, f0) in m, m/s, Hz (meaningful where :attr:`initialized`).
    cov : np.ndarray, shape (N, K, 5, 5)
        Their covariances.
    initialized : np.ndarray of bool, shape (N, K)
        The track exists (a first measurement was received).
    repairs : np.ndarray of int64, shape (N, K)
        Repaired predicts and updates since construction, per filter.
    reinitializations : np.ndarray of int64, shape (N, K)
        Tracks restarted by the divergence test since the episode's :meth:`reset`.
    """

    def __init__(
        self,
        config: TMAConfig,
        dt: float,
        sigma_eps: Sequence[float | None],
        n_envs: int,
        laws: Sequence[TargetLaw | None] | None = None,
    ) -> None:
        self.config = dataclasses.replace(config, kernel="numba")
        self.dt = float(dt)
        self.n_envs = int(n_envs)
        self.n_targets = len(sigma_eps)
        if laws is None:
            laws = [None] * self.n_targets
        if len(laws) != self.n_targets:
            raise ValueError(f"laws: expected {self.n_targets} (one per target), got {len(laws)}")
        self._laws = list(laws)
        #: one TargetTracker per target: its kernel's matrices are the batch's, and it runs the
        #: rare repairs (so that the repair logic is TargetTracker's own)
        self._scratch = [
            TargetTracker(self.config, self.dt, s, law)
            for s, law in zip(sigma_eps, self._laws, strict=True)
        ]
        kernel: Any = self._scratch[0]._kernel  # tracker._NumbaKernel: F, R, weights, lambda
        self._transition = kernel.transition
        self._r = kernel.r
        self._wm, self._wc, self._lam = kernel.wm, kernel.wc, float(kernel.lam)
        self._sound_speed = float(kernel.sound_speed)
        qs: list[Any] = [tr._kernel for tr in self._scratch]
        self._q = np.ascontiguousarray(np.stack([kq.q for kq in qs]))
        m, k = self.n_envs * self.n_targets, self.n_targets
        self._x = np.zeros((m, STATE_DIM))
        self._p = np.zeros((m, STATE_DIM, STATE_DIM))
        self._good_x = np.zeros((m, STATE_DIM))
        self._good_p = np.zeros((m, STATE_DIM, STATE_DIM))
        self._init = np.zeros(m, dtype=bool)
        self._repairs = np.zeros(m, dtype=np.int64)
        #: TargetTracker.step_index and the range spread of each track's prior
        self._step_index = np.zeros(m, dtype=np.int64)
        self._prior_range_std = np.zeros(m)
        # the divergence test's state, as TargetTracker's, by rows
        w, b = self.config.nis_window, self.config.reinit_window
        self._nis_threshold = self._scratch[0].nis_threshold
        self._nis = np.zeros((m, w))
        self._n_nis = np.zeros(m, dtype=np.int64)
        self._buf_z = np.zeros((m, b, 2))
        self._buf_c = np.zeros((m, b, 4))
        self._buf_k = np.zeros((m, b), dtype=np.int64)
        self._n_buf = np.zeros(m, dtype=np.int64)
        self._reinits = np.zeros(m, dtype=np.int64)
        self._q_index = np.tile(np.arange(k, dtype=np.int64), self.n_envs)

    # ---- views ----------------------------------------------------------------------------

    @property
    def mean(self) -> np.ndarray:
        """Estimates, shape (N, K, 5) (a view: do not write)."""
        return self._x.reshape(self.n_envs, self.n_targets, STATE_DIM)

    @property
    def cov(self) -> np.ndarray:
        """Covariances, shape (N, K, 5, 5) (a view: do not write)."""
        return self._p.reshape(self.n_envs, self.n_targets, STATE_DIM, STATE_DIM)

    @property
    def initialized(self) -> np.ndarray:
        """Which tracks exist, shape (N, K) (a view: do not write)."""
        return self._init.reshape(self.n_envs, self.n_targets)

    @property
    def repairs(self) -> np.ndarray:
        """Repair counts, shape (N, K) (a view: do not write)."""
        return self._repairs.reshape(self.n_envs, self.n_targets)

    @property
    def reinitializations(self) -> np.ndarray:
        """Re-initialisations since each episode's reset, shape (N, K) (a view: do not write)."""
        return self._reinits.reshape(self.n_envs, self.n_targets)

    def filter_index(self, envs: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Flat filter rows ``env K + target`` (int64, the broadcast shape)."""
        return np.asarray(envs, dtype=np.int64) * self.n_targets + np.asarray(
            targets, dtype=np.int64
        )

    # ---- life cycle ----------------------------------------------------------------------

    def reset(self, envs: np.ndarray) -> None:
        """Forget the tracks of episodes ``envs`` (int, shape (n,)): a new episode starts."""
        rows = self.filter_index(np.asarray(envs)[:, None], np.arange(self.n_targets)[None, :])
        self._init[rows.ravel()] = False
        self._reinits[rows.ravel()] = 0  # a new episode's trackers

    def initialize(
        self,
        filters: np.ndarray,
        carrier_xy: np.ndarray,
        bearing: np.ndarray,
        frequency: np.ndarray,
        steps: np.ndarray | None = None,
        carrier_vxy: np.ndarray | None = None,
    ) -> None:
        """Start tracks from first measurements, as :meth:`TargetTracker.initialize`.

        Parameters
        ----------
        filters : np.ndarray of int, shape (m,)
            Flat filter rows (see :meth:`filter_index`).
        carrier_xy : np.ndarray, shape (m, 2)
            Carrier position (m) at the measurement.
        bearing, frequency : np.ndarray, shape (m,)
            The measurements (rad, Hz).
        steps : np.ndarray of int, shape (m,), optional
            Time steps since the target law's time 0 (default 0), as ``TargetTracker``'s
            ``step``.
        carrier_vxy : np.ndarray, shape (m, 2), optional
            Carrier velocity (m/s): with it the measurements join the re-initialisation
            window, as in ``TargetTracker.initialize``.
        """
        rows = np.asarray(filters).tolist()
        when = [0] * len(rows) if steps is None else np.asarray(steps).tolist()
        for j, f in enumerate(rows):
            # the tracker's own prior (range_prior, velocity_prior, initial_state), one call
            # per new track
            k = int(when[j])
            law = self._laws[f % self.n_targets]
            r0, sr = range_prior(self.config, law, k, carrier_xy[j])
            v = velocity_prior(self.config, law, k)
            x, p = initial_state(
                self.config, carrier_xy[j], float(bearing[j]), float(frequency[j]), r0, sr, v
            )
            self._step_index[f] = k
            self._prior_range_std[f] = sr
            self._n_nis[f] = 0
            self._n_buf[f] = 0
            self._x[f], self._p[f] = x, p
            self._good_x[f], self._good_p[f] = x, p
            self._init[f] = True
        if carrier_vxy is not None and rows:
            idx = np.asarray(rows, dtype=np.int64)
            z = np.column_stack([np.asarray(bearing, float), np.asarray(frequency, float)])
            car = np.concatenate([np.asarray(carrier_xy, float), np.asarray(carrier_vxy, float)], 1)
            self._remember(idx, z, car)

    def set_state(self, env: int, target: int, mean: Sequence[float], cov: np.ndarray) -> None:
        """Overwrite one estimate, as :meth:`TargetTracker.set_state` (checkpoints, tests)."""
        f = int(self.filter_index(np.array(env), np.array(target)))
        tracker = self._load(f)
        tracker.set_state(mean, cov)
        self._store(f, tracker)
        self._init[f] = True

    # ---- filtering -----------------------------------------------------------------------

    def step(
        self, filters: np.ndarray, measured: np.ndarray, z: np.ndarray, carrier: np.ndarray
    ) -> np.ndarray:
        """One time step of existing tracks: predict all, then update those with a measurement.

        As :meth:`TargetTracker.step` of an initialised tracker.

        Parameters
        ----------
        filters : np.ndarray of int, shape (m,)
            Flat rows of initialised filters.
        measured : np.ndarray of bool, shape (m,)
            Which of them have a measurement at the end of the step.
        z : np.ndarray, shape (m, 2)
            Bearing (rad) and frequency (Hz) (read where ``measured``).
        carrier : np.ndarray, shape (m, 4)
            Carrier (x, y, vx, vy) at the end of the step (m, m/s).

        Returns
        -------
        np.ndarray of bool, shape (m,)
            The step was repaired (``TargetTracker.last_step_repaired``).
        """
        filters = np.ascontiguousarray(filters, dtype=np.int64)
        repaired = np.zeros(filters.size, dtype=bool)
        if filters.size == 0:
            return repaired
        status = predict_batch(
            self._x,
            self._p,
            self._good_x,
            self._good_p,
            filters,
            self._q_index,
            self._transition,
            self._q,
            self._wm,
            self._wc,
            self._lam,
        )
        for j in np.flatnonzero(status != OK).tolist():
            repaired[j] = self._host_step(int(filters[j]), None, None)  # counts its step
        self._step_index[filters[status == OK]] += 1  # as TargetTracker.predict
        sel = np.flatnonzero(measured)
        if sel.size:
            zs = np.ascontiguousarray(z[sel], dtype=float)
            cs = np.ascontiguousarray(carrier[sel], dtype=float)
            nis = np.empty(sel.size)
            status = update_batch(
                self._x,
                self._p,
                self._good_x,
                self._good_p,
                filters[sel],
                zs,
                cs,
                self._r,
                self._sound_speed,
                self._wm,
                self._wc,
                self._lam,
                nis,
            )
            for j in np.flatnonzero(status != OK).tolist():  # the whole update on the host
                i = int(sel[j])
                repaired[i] |= self._host_step(int(filters[i]), zs[j], cs[j])
            ok = np.flatnonzero(status == OK)
            self._after_update(filters[sel[ok]], zs[ok], cs[ok], nis[ok])
        return repaired

    def _remember(self, rows: np.ndarray, z: np.ndarray, carrier: np.ndarray) -> None:
        """``TargetTracker._remember`` for filters ``rows`` (distinct), arrays by rows."""
        for buf in (self._buf_z, self._buf_c, self._buf_k):
            buf[rows, :-1] = buf[rows, 1:]
        self._buf_z[rows, -1] = z
        self._buf_c[rows, -1] = carrier
        self._buf_k[rows, -1] = self._step_index[rows]
        self._n_buf[rows] = np.minimum(self._n_buf[rows] + 1, self._buf_k.shape[1])

    def _after_update(
        self, rows: np.ndarray, z: np.ndarray, carrier: np.ndarray, nis: np.ndarray
    ) -> None:
        """What ``TargetTracker.update`` does after the kernel: remember, test, re-initialise."""
        if rows.size == 0:
            return
        self._remember(rows, z, carrier)
        w = self.config.nis_window
        if w == 0:
            return
        finite = np.isfinite(nis)
        rows, nis = rows[finite], nis[finite]
        self._nis[rows, :-1] = self._nis[rows, 1:]
        self._nis[rows, -1] = nis
        self._n_nis[rows] += 1
        total = np.zeros(rows.size)
        for j in range(w):  # TargetTracker.test_divergence's sum, oldest first
            total += self._nis[rows, j]
        fired = (self._n_nis[rows] >= w) & (total > self._nis_threshold)
        for f in rows[fired].tolist():
            tracker = self._load(f)
            before = tracker.reinitializations
            tracker.reinitialize()
            self._store(f, tracker)
            self._reinits[f] += tracker.reinitializations - before

    # ---- the rare host path --------------------------------------------------------------

    def _load(self, f: int) -> TargetTracker:
        """The scratch tracker of filter ``f``'s target, holding filter ``f``'s state."""
        tracker = self._scratch[f % self.n_targets]
        # TargetTracker's private state: the batch holds that state by rows; a filter without
        # a track is a fresh tracker (no state, no last good state)
        if self._init[f]:
            tracker._x, tracker._p = self._x[f].copy(), self._p[f].copy()
            tracker._good_x, tracker._good_p = self._good_x[f].copy(), self._good_p[f].copy()
        else:
            tracker._x = tracker._p = tracker._good_x = tracker._good_p = None
        tracker.step_index = int(self._step_index[f])
        tracker._prior_range_std = float(self._prior_range_std[f])
        tracker._nis, tracker._n_nis = self._nis[f].copy(), int(self._n_nis[f])
        tracker._buf_z, tracker._buf_c = self._buf_z[f].copy(), self._buf_c[f].copy()
        tracker._buf_k, tracker._n_buf = self._buf_k[f].copy(), int(self._n_buf[f])
        return tracker

    def _store(self, f: int, tracker: TargetTracker) -> None:
        assert tracker._x is not None and tracker._p is not None
        assert tracker._good_x is not None and tracker._good_p is not None
        self._x[f], self._p[f] = tracker._x, tracker._p
        self._good_x[f], self._good_p[f] = tracker._good_x, tracker._good_p
        self._step_index[f] = tracker.step_index
        self._prior_range_std[f] = tracker._prior_range_std
        self._nis[f], self._n_nis[f] = tracker._nis, tracker._n_nis
        self._buf_z[f], self._buf_c[f] = tracker._buf_z, tracker._buf_c
        self._buf_k[f], self._n_buf[f] = tracker._buf_k, tracker._n_buf

    def _host_step(self, f: int, z: np.ndarray | None, carrier: np.ndarray | None) -> bool:
        """Rerun filter ``f``'s predict (``z`` None) or update through a ``TargetTracker``.

        The tracker recomputes the step with the same numba kernel (so the same result the
        batch got) and repairs it with its own logic; an update then also runs its divergence
        test (and re-initialisation) there. Returns True when it was repaired.
        """
        tracker = self._load(f)
        before, reinits = tracker.repairs, tracker.reinitializations
        if z is None:
            tracker.predict()
        else:
            assert carrier is not None
            tracker.update(z[0], z[1], carrier[:2].tolist(), carrier[2:].tolist())
        self._store(f, tracker)
        repaired = tracker.repairs > before
        self._repairs[f] += tracker.repairs - before
        self._reinits[f] += tracker.reinitializations - reinits
        return bool(repaired)


__all__ = ["RAISED", "BatchedTracker", "predict_batch", "update_batch"]
