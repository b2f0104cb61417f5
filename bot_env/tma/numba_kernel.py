"""A numba port of the TMA filter's Unscented Kalman filter (the ``kernel="numba"`` option).

The mathematics is exactly that of :class:`filterpy.kalman.UnscentedKalmanFilter` with
:class:`filterpy.kalman.MerweScaledSigmaPoints`, as used by
:class:`bot_env.tma.tracker.TargetTracker` with ``kernel="filterpy"``:

* sigma points ``x``, ``x + U[k]``, ``x - U[k]`` (rows ``k`` of the *upper* Cholesky factor
  ``U`` of ``(n + lambda) P``, ``U^T U = (n + lambda) P``, as ``scipy.linalg.cholesky``
  returns it), ``lambda = alpha^2 (n + kappa) - n``;
* weights ``Wm = Wc = 1 / (2 (n + lambda))`` except ``Wm[0] = lambda / (n + lambda)`` and
  ``Wc[0] = Wm[0] + 1 - alpha^2 + beta``;
* predict: points through the linear NCV transition, weighted mean, weighted outer products
  of the residuals plus ``Q``;
* update: points of the prior through the bearing / Doppler measurement function, circular
  weighted mean of the bearing, bearing residuals wrapped to [-pi, pi), ``S`` plus ``R``,
  cross-covariance ``Pxz``, gain ``K = Pxz inv(S)``, ``x + K y`` and ``P - K S K^T``.

Both kernels then symmetrise ``P`` and test it with the same Cholesky factorisation the next
sigma-point draw needs. The results agree with filterpy to rounding (about 1e-11 of a standard
deviation after 60 steps; the tests demand 1e-8).

Compilation is lazy: the functions are compiled on their first call (``cache=False``, so once
per process), which takes a few seconds; later calls cost microseconds. Run
``benchmarks/tma_filter.py`` for the figures.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: kernel status codes (shared with the filterpy kernel in :mod:`bot_env.tma.tracker`)
OK = 0
INPUT_NOT_PD = 1  # the input covariance has no Cholesky factor: no sigma points
OUTPUT_NOT_FINITE = 2  # the new mean or covariance holds NaN or inf
OUTPUT_NOT_PD = 3  # the new covariance has no Cholesky factor


@numba.njit(cache=False)
def wrap(angle: float) -> float:
    """Wrap an angle (rad) to [-pi, pi), as :func:`bot_env.models.geometry.wrap_angle`."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=False)
def cholesky_upper(a: np.ndarray, u: np.ndarray) -> bool:
    """Upper Cholesky factor ``u`` (``u^T u = a``) from the upper triangle of ``a``.

    Parameters
    ----------
    a : np.ndarray, shape (n, n)
        Symmetric matrix (only its upper triangle is read, as LAPACK ``potrf('U')``).
    u : np.ndarray, shape (n, n)
        Output, overwritten.

    Returns
    -------
    bool
        False when a pivot is not positive (or NaN): ``a`` is not positive definite.
    """
    n = a.shape[0]
    u[:, :] = 0.0
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= u[k, j] * u[k, j]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        u[j, j] = d
        for i in range(j + 1, n):
            t = a[j, i]
            for k in range(j):
                t -= u[k, j] * u[k, i]
            u[j, i] = t / d
    return True


@numba.njit(cache=False)
def sigma_points(x: np.ndarray, p: np.ndarray, lam: float, sigmas: np.ndarray) -> bool:
    """Merwe scaled sigma points of N(x, p), in filterpy's order.

    Parameters
    ----------
    x : np.ndarray, shape (n,)
    p : np.ndarray, shape (n, n)
    lam : float
        ``lambda = alpha^2 (n + kappa) - n``.
    sigmas : np.ndarray, shape (2n + 1, n)
        Output, overwritten: ``x``, then ``x + U[k]`` for k < n, then ``x - U[k]``.

    Returns
    -------
    bool
        False when ``(n + lam) p`` is not positive definite (``sigmas`` is then invalid).
    """
    n = x.shape[0]
    u = np.empty((n, n))
    if not cholesky_upper((n + lam) * p, u):
        return False
    for j in range(n):
        sigmas[0, j] = x[j]
    for k in range(n):
        for j in range(n):
            sigmas[k + 1, j] = x[j] + u[k, j]
            sigmas[n + k + 1, j] = x[j] - u[k, j]
    return True


@numba.njit(cache=False)
def measurement(s: np.ndarray, carrier: np.ndarray, sound_speed: float, out: np.ndarray) -> None:
    """Bearing (rad) and received frequency (Hz) of state ``s`` seen from the carrier.

    Parameters
    ----------
    s : np.ndarray, shape (5,)
        Target state (x, vx, y, vy, f0) in m, m/s, Hz.
    carrier : np.ndarray, shape (4,)
        Carrier position and velocity (x, y, vx, vy) in m and m/s.
    sound_speed : float
        c (m/s).
    out : np.ndarray, shape (2,)
        Output: bearing clockwise from north in [-pi, pi), frequency ``f0 (1 - rdot / c)``.
    """
    dx = s[0] - carrier[0]
    dy = s[2] - carrier[1]
    dvx = s[1] - carrier[2]
    dvy = s[3] - carrier[3]
    out[0] = wrap(math.atan2(dx, dy))
    r = max(np.hypot(dx, dy), 1e-9)
    rdot = (dx * dvx + dy * dvy) / r
    out[1] = s[4] * (1.0 - rdot / sound_speed)


@numba.njit(cache=False)
def _symmetrise_and_check(
    x: np.ndarray, p: np.ndarray, lam: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """``0.5 (P + P^T)`` and the status of the pair (finite, Cholesky of ``(n + lam) P``)."""
    ps = 0.5 * (p + p.T)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(ps))):
        return x, ps, OUTPUT_NOT_FINITE
    u = np.empty_like(ps)
    if not cholesky_upper((x.shape[0] + lam) * ps, u):
        return x, ps, OUTPUT_NOT_PD
    return x, ps, OK


@numba.njit(cache=False)
def ukf_predict(
    x: np.ndarray,
    p: np.ndarray,
    transition: np.ndarray,
    q: np.ndarray,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """UKF prediction through a linear transition.

    Parameters
    ----------
    x : np.ndarray, shape (n,)
    p : np.ndarray, shape (n, n)
    transition : np.ndarray, shape (n, n)
        F of ``x_{t+1} = F x_t``.
    q : np.ndarray, shape (n, n)
        Process noise covariance.
    wm, wc : np.ndarray, shape (2n + 1,)
        Mean and covariance weights.
    lam : float
        Sigma-point lambda.

    Returns
    -------
    x, P, status
        Predicted mean (n,), symmetrised covariance (n, n) and a status code
        (:data:`OK`, :data:`INPUT_NOT_PD`, :data:`OUTPUT_NOT_FINITE`, :data:`OUTPUT_NOT_PD`).
    """
    n = x.shape[0]
    m = 2 * n + 1
    sig = np.empty((m, n))
    if not sigma_points(x, p, lam, sig):
        return x.copy(), p.copy(), INPUT_NOT_PD
    sf = np.zeros((m, n))
    for i in range(m):
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += transition[r, c] * sig[i, c]
            sf[i, r] = acc
    xm = np.zeros(n)
    for i in range(m):
        for r in range(n):
            xm[r] += wm[i] * sf[i, r]
    pn = q.copy()
    for i in range(m):
        for r in range(n):
            dr = sf[i, r] - xm[r]
            for c in range(n):
                pn[r, c] += wc[i] * dr * (sf[i, c] - xm[c])
    return _symmetrise_and_check(xm, pn, lam)


@numba.njit(cache=False)
def nis_of(y0: float, y1: float, si: np.ndarray) -> float:
    """Normalised innovation squared ``y^T S^-1 y`` of a 2-D innovation (dimensionless).

    The one expression every kernel uses (the batched kernel and the filterpy kernel write
    the same products in the same order), so that their divergence tests see the same number.

    Parameters
    ----------
    y0, y1 : float
        Innovation: bearing residual (rad, wrapped) and frequency residual (Hz).
    si : np.ndarray, shape (2, 2)
        Inverse of the innovation covariance S.
    """
    return y0 * (si[0, 0] * y0 + si[0, 1] * y1) + y1 * (si[1, 0] * y0 + si[1, 1] * y1)


@numba.njit(cache=False)
def ukf_update_nis(
    x: np.ndarray,
    p: np.ndarray,
    z: np.ndarray,
    r_cov: np.ndarray,
    carrier: np.ndarray,
    sound_speed: float,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """UKF update with one (bearing, frequency) measurement, and its innovation's NIS.

    Parameters
    ----------
    x : np.ndarray, shape (5,)
        Prior mean (x, vx, y, vy, f0).
    p : np.ndarray, shape (5, 5)
        Prior covariance.
    z : np.ndarray, shape (2,)
        Measured bearing (rad) and frequency (Hz).
    r_cov : np.ndarray, shape (2, 2)
        Measurement noise covariance R.
    carrier : np.ndarray, shape (4,)
        Carrier (x, y, vx, vy) at the measurement time, m and m/s.
    sound_speed : float
        c (m/s).
    wm, wc : np.ndarray, shape (11,)
        Mean and covariance weights.
    lam : float
        Sigma-point lambda.

    Returns
    -------
    x, P, status, nis
        Posterior mean (5,), symmetrised covariance (5, 5), a status code, and the normalised
        innovation squared ``y^T S^-1 y`` (:func:`nis_of`; NaN without sigma points).
    """
    n = x.shape[0]
    m = 2 * n + 1
    sig = np.empty((m, n))
    if not sigma_points(x, p, lam, sig):
        return x.copy(), p.copy(), INPUT_NOT_PD, math.nan
    sh = np.empty((m, 2))
    h = np.empty(2)
    for i in range(m):
        measurement(sig[i], carrier, sound_speed, h)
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
    zp = np.array([wrap(math.atan2(s_sin, s_cos)), f_mean])
    s_cov = r_cov.copy()
    pxz = np.zeros((n, 2))
    dz = np.empty(2)
    for i in range(m):
        dz[0] = wrap(sh[i, 0] - zp[0])
        dz[1] = sh[i, 1] - zp[1]
        for a in range(2):
            for b in range(2):
                s_cov[a, b] += wc[i] * dz[a] * dz[b]
        for a in range(n):
            dx = sig[i, a] - x[a]
            for b in range(2):
                pxz[a, b] += wc[i] * dx * dz[b]
    si = np.linalg.inv(s_cov)
    y = np.array([wrap(z[0] - zp[0]), z[1] - zp[1]])
    gain = np.zeros((n, 2))
    for a in range(n):
        for b in range(2):
            gain[a, b] = pxz[a, 0] * si[0, b] + pxz[a, 1] * si[1, b]
    # P - K (S K^T), in filterpy's order of products
    skt = np.zeros((2, n))
    for a in range(2):
        for b in range(n):
            skt[a, b] = s_cov[a, 0] * gain[b, 0] + s_cov[a, 1] * gain[b, 1]
    xn = x.copy()
    pn = p.copy()
    for a in range(n):
        xn[a] += gain[a, 0] * y[0] + gain[a, 1] * y[1]
        for b in range(n):
            pn[a, b] -= gain[a, 0] * skt[0, b] + gain[a, 1] * skt[1, b]
    xo, po, status = _symmetrise_and_check(xn, pn, lam)
    return xo, po, status, nis_of(y[0], y[1], si)


@numba.njit(cache=False)
def ukf_update(
    x: np.ndarray,
    p: np.ndarray,
    z: np.ndarray,
    r_cov: np.ndarray,
    carrier: np.ndarray,
    sound_speed: float,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """UKF update with one (bearing, frequency) measurement (:func:`ukf_update_nis`).

    Returns
    -------
    x, P, status
        Posterior mean (5,), symmetrised covariance (5, 5) and a status code.
    """
    xo, po, status, _ = ukf_update_nis(x, p, z, r_cov, carrier, sound_speed, wm, wc, lam)
    return xo, po, status
