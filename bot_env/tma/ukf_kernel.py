"""The TMA's run-time filter: one numba UKF predict or update for many filters at once.

filterpy's ``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints`` (the reference,
:mod:`bot_env.tma.ukf_filterpy`; equal to about 1e-11 of a standard deviation after 60 steps),
with ``h(x)`` of :func:`bot_env.models.measurement.bearing_frequency`, a circular bearing mean
and wrapped residuals, in filterpy's order of products. Each result is symmetrised and given a
status (:func:`symmetrise_and_check`) that the bank accepts or repairs. Rows are independent,
so a filter's result does not depend on its batch. Every kernel is cached on disk
(``cache=True``), so a new process loads them instead of compiling them again; the update
calls ``h(x)`` of :mod:`bot_env.models.measurement`, whose changes numba's cache does not see:
after editing it, clear the caches (CONTRIBUTING.md, "numba's disk cache").
"""

from __future__ import annotations

import math

import numba
import numpy as np

from bot_env.models.measurement import bearing_frequency, wrap

#: status of a predict or update: accepted as it is
OK = 0
#: the input covariance has no Cholesky factor: no sigma points
INPUT_NOT_PD = 1
#: the new mean or covariance holds NaN or inf
OUTPUT_NOT_FINITE = 2
#: the new covariance has no Cholesky factor
OUTPUT_NOT_PD = 3
#: the innovation covariance ``S`` could not be inverted (the result is the prior)
RAISED = 4


@numba.njit(cache=True)
def cholesky_upper(a: np.ndarray, u: np.ndarray) -> bool:
    """Upper Cholesky factor ``u`` (n, n) (``u^T u = a``) of a symmetric ``a`` (n, n), in place.

    Reads the upper triangle of ``a`` (as LAPACK ``potrf('U')``); False when it is not positive
    definite (a pivot <= 0 or NaN).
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


@numba.njit(cache=True)
def _scaled_factor(p: np.ndarray, lam: float, scaled: np.ndarray, u: np.ndarray) -> bool:
    """``u`` = upper Cholesky factor of ``(n + lam) p`` (``scaled``: scratch); False if none."""
    n = p.shape[0]
    c = n + lam
    for a in range(n):
        for b in range(n):
            scaled[a, b] = c * p[a, b]
    return cholesky_upper(scaled, u)


@numba.njit(cache=True)
def has_sigma_points(p: np.ndarray, lam: float) -> bool:
    """True when ``(n + lam) p`` (n, n) is finite and has a Cholesky factor (sigma points)."""
    n = p.shape[0]
    for a in range(n):
        for b in range(n):
            if not math.isfinite(p[a, b]):
                return False
    return _scaled_factor(p, lam, np.empty((n, n)), np.empty((n, n)))


@numba.njit(cache=True)
def _sigma_points(
    x: np.ndarray, p: np.ndarray, lam: float, sig: np.ndarray, scaled: np.ndarray, u: np.ndarray
) -> bool:
    """Merwe scaled sigma points of N(x, p) into ``sig`` (2n + 1, n), in filterpy's order."""
    n = x.shape[0]
    if not _scaled_factor(p, lam, scaled, u):
        return False
    sig[0] = x
    for k in range(n):
        for j in range(n):
            sig[k + 1, j] = x[j] + u[k, j]
            sig[n + k + 1, j] = x[j] - u[k, j]
    return True


@numba.njit(cache=True)
def symmetrise_and_check(
    x: np.ndarray, p: np.ndarray, lam: float, ps: np.ndarray, scaled: np.ndarray, u: np.ndarray
) -> int:
    """``ps = 0.5 (p + p^T)`` and the status of ``(x, ps)``: the one acceptance test.

    :data:`OUTPUT_NOT_FINITE`, :data:`OUTPUT_NOT_PD` (no Cholesky factor of ``(n + lam) ps``) or
    :data:`OK`; ``scaled``, ``u``: (n, n) scratch.
    """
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
    if not _scaled_factor(ps, lam, scaled, u):
        return OUTPUT_NOT_PD
    return OK


@numba.njit(cache=True)
def check_rows(x: np.ndarray, p: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`symmetrise_and_check` of each row (filterpy's kernel): ``p`` (m, n, n), status."""
    m, n = x.shape[0], x.shape[1]
    out = np.empty((m, n, n))
    status = np.empty(m, dtype=np.int64)
    scaled = np.empty((n, n))
    u = np.empty((n, n))
    for j in range(m):
        status[j] = symmetrise_and_check(x[j], p[j], lam, out[j], scaled, u)
    return out, status


@numba.njit(cache=True)
def nis_of(y0: float, y1: float, si: np.ndarray) -> float:
    """NIS ``y^T S^-1 y`` of residuals ``y0`` (rad, wrapped) and ``y1`` (Hz); ``si``: ``S^-1``."""
    return y0 * (si[0, 0] * y0 + si[0, 1] * y1) + y1 * (si[1, 0] * y0 + si[1, 1] * y1)


@numba.njit(cache=True)
def predict_rows(
    x: np.ndarray,
    p: np.ndarray,
    rows: np.ndarray,
    q_index: np.ndarray,
    transition: np.ndarray,
    q: np.ndarray,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """UKF predictions of the m filters ``rows`` of a bank through the linear NCV transition.

    Parameters
    ----------
    x, p : np.ndarray, shapes (M, 5), (M, 5, 5)
        The bank's means (x, vx, y, vy, f0) (m, m/s, Hz) and covariances; read, not written.
    rows, q_index : np.ndarray of int64, shapes (m,), (M,)
        The filters to predict; each bank filter's row of ``q`` (its target).
    transition, q : np.ndarray, shapes (5, 5), (K, 5, 5)
        F, and the process noise Q of each target's filter.
    wm, wc, lam : np.ndarray (11,), np.ndarray (11,), float
        Sigma-point weights and lambda.

    Returns
    -------
    x, p, status : np.ndarray, shapes (m, 5), (m, 5, 5), (m,)
        Predicted means and symmetrised covariances (the input where the status is
        :data:`INPUT_NOT_PD`); :data:`OK`, :data:`INPUT_NOT_PD`, :data:`OUTPUT_NOT_FINITE` or
        :data:`OUTPUT_NOT_PD` (int64).
    """
    n_rows, n = rows.shape[0], x.shape[1]
    m = 2 * n + 1
    x_out = np.empty((n_rows, n))
    p_out = np.empty((n_rows, n, n))
    status = np.empty(n_rows, dtype=np.int64)
    sig = np.empty((m, n))
    sf = np.empty((m, n))
    pn = np.empty((n, n))
    scaled = np.empty((n, n))
    u = np.empty((n, n))
    for j in range(n_rows):
        xf = x[rows[j]]
        if not _sigma_points(xf, p[rows[j]], lam, sig, scaled, u):
            x_out[j] = xf
            p_out[j] = p[rows[j]]
            status[j] = INPUT_NOT_PD
            continue
        for i in range(m):
            for r in range(n):
                acc = 0.0
                for c in range(n):
                    acc += transition[r, c] * sig[i, c]
                sf[i, r] = acc
        xm = x_out[j]
        xm[:] = 0.0
        for i in range(m):
            for r in range(n):
                xm[r] += wm[i] * sf[i, r]
        pn[:, :] = q[q_index[rows[j]]]
        for i in range(m):
            for r in range(n):
                dr = sf[i, r] - xm[r]
                for c in range(n):
                    pn[r, c] += wc[i] * dr * (sf[i, c] - xm[c])
        status[j] = symmetrise_and_check(xm, pn, lam, p_out[j], scaled, u)
    return x_out, p_out, status


@numba.njit(cache=True, inline="always")
def _measurement_moments(sig, xf, car, sound_speed, wm, wc, r_cov, sh, h, dz, s_cov, pxz):
    """The predicted bearing (circular mean) and frequency; ``s_cov`` (S) and ``pxz`` in place."""
    m, n = sig.shape[0], sig.shape[1]
    for i in range(m):
        bearing_frequency(sig[i], car, sound_speed, h)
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
    s_cov[:, :] = r_cov
    pxz[:, :] = 0.0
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
    return zp0, zp1


@numba.njit(cache=True, inline="always")
def _corrected(xf, pf, y0, y1, si, s_cov, pxz, gain, skt, xn, pn):
    """``xn = x + K y`` and ``pn = P - K (S K^T)`` with ``K = Pxz S^-1`` (filterpy's order)."""
    n = xf.shape[0]
    for a in range(n):
        for b in range(2):
            gain[a, b] = pxz[a, 0] * si[0, b] + pxz[a, 1] * si[1, b]
    for a in range(2):
        for b in range(n):
            skt[a, b] = s_cov[a, 0] * gain[b, 0] + s_cov[a, 1] * gain[b, 1]
    xn[:] = xf
    pn[:, :] = pf
    for a in range(n):
        xn[a] += gain[a, 0] * y0 + gain[a, 1] * y1
        for b in range(n):
            pn[a, b] -= gain[a, 0] * skt[0, b] + gain[a, 1] * skt[1, b]


@numba.njit(cache=True)
def update_rows(
    x: np.ndarray,
    p: np.ndarray,
    rows: np.ndarray,
    z: np.ndarray,
    carrier: np.ndarray,
    r_cov: np.ndarray,
    sound_speed: float,
    wm: np.ndarray,
    wc: np.ndarray,
    lam: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """UKF updates of the m filters ``rows`` of a bank, one (bearing, frequency) measurement each.

    Parameters
    ----------
    x, p, rows, wm, wc, lam
        As :func:`predict_rows`'s (``x``, ``p``: the prior).
    z, carrier : np.ndarray, shapes (m, 2), (m, 4)
        Measured bearing (rad) and frequency (Hz); carrier (x, y, vx, vy) then (m, m/s).
    r_cov, sound_speed : np.ndarray (2, 2), float
        Measurement noise covariance R and c (m/s).

    Returns
    -------
    x, p, status : np.ndarray, shapes (m, 5), (m, 5, 5), (m,)
        As :func:`predict_rows`'s (the prior where :data:`INPUT_NOT_PD`), and :data:`RAISED`
        (with the prior) where ``S`` could not be inverted.
    nis : np.ndarray, shape (m,)
        Each update's normalised innovation squared (:func:`nis_of`), NaN where not computed.
    """
    n_rows, n = rows.shape[0], x.shape[1]
    m = 2 * n + 1
    x_out = np.empty((n_rows, n))
    p_out = np.empty((n_rows, n, n))
    status = np.empty(n_rows, dtype=np.int64)
    nis = np.full(n_rows, math.nan)
    sig = np.empty((m, n))
    sh = np.empty((m, 2))
    h = np.empty(2)
    s_cov = np.empty((2, 2))
    pxz = np.empty((n, 2))
    dz = np.empty(2)
    gain = np.empty((n, 2))
    skt = np.empty((2, n))
    pn = np.empty((n, n))
    scaled = np.empty((n, n))
    u = np.empty((n, n))
    for j in range(n_rows):
        xf = x[rows[j]]
        pf = p[rows[j]]
        if not _sigma_points(xf, pf, lam, sig, scaled, u):
            x_out[j] = xf
            p_out[j] = pf
            status[j] = INPUT_NOT_PD
            continue
        zp0, zp1 = _measurement_moments(
            sig, xf, carrier[j], sound_speed, wm, wc, r_cov, sh, h, dz, s_cov, pxz
        )
        try:
            si = np.linalg.inv(s_cov)
        except Exception:  # numba catches no exception class; inv() raises LinAlgError here
            x_out[j] = xf
            p_out[j] = pf
            status[j] = RAISED
            continue
        y0 = wrap(z[j, 0] - zp0)
        y1 = z[j, 1] - zp1
        nis[j] = nis_of(y0, y1, si)
        xn = x_out[j]
        _corrected(xf, pf, y0, y1, si, s_cov, pxz, gain, skt, xn, pn)
        status[j] = symmetrise_and_check(xn, pn, lam, p_out[j], scaled, u)
    return x_out, p_out, status, nis


class NumbaUKF:
    """The numba kernels bound to one filter model (the bank's run-time kernel).

    Parameters
    ----------
    transition, q, r_cov, sound_speed, wm, wc, lam
        As :func:`predict_rows`'s and :func:`update_rows`'s.
    """

    def __init__(
        self,
        transition: np.ndarray,
        q: np.ndarray,
        r_cov: np.ndarray,
        sound_speed: float,
        wm: np.ndarray,
        wc: np.ndarray,
        lam: float,
    ) -> None:
        self.transition = np.ascontiguousarray(transition, dtype=float)
        self.q = np.ascontiguousarray(q, dtype=float)
        self.r_cov = np.ascontiguousarray(r_cov, dtype=float)
        self.sound_speed = float(sound_speed)
        self.wm = np.ascontiguousarray(wm, dtype=float)
        self.wc = np.ascontiguousarray(wc, dtype=float)
        self.lam = float(lam)

    def predict_rows(
        self, x: np.ndarray, p: np.ndarray, rows: np.ndarray, q_index: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`predict_rows` of the filters ``rows`` of means ``x`` (M, 5), covariances ``p``."""
        return predict_rows(
            x, p, rows, q_index, self.transition, self.q, self.wm, self.wc, self.lam
        )

    def update_rows(
        self,
        x: np.ndarray,
        p: np.ndarray,
        rows: np.ndarray,
        z: np.ndarray,
        carrier: np.ndarray,
        q_index: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:func:`update_rows` of the filters ``rows``: ``z`` (m, 2), carriers (m, 4)."""
        return update_rows(
            x, p, rows, z, carrier, self.r_cov, self.sound_speed, self.wm, self.wc, self.lam
        )


__all__ = [
    "INPUT_NOT_PD",
    "OK",
    "OUTPUT_NOT_FINITE",
    "OUTPUT_NOT_PD",
    "RAISED",
    "NumbaUKF",
    "check_rows",
    "cholesky_upper",
    "has_sigma_points",
    "nis_of",
    "predict_rows",
    "symmetrise_and_check",
    "update_rows",
]
