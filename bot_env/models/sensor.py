"""The carrier's passive sonar as a sensor: detection, then a bearing and a frequency.

For the targets of many episodes at once: target ``k`` is detected when
``SE_k = SL_k - TL_k - (NL - DI) - DT > 0`` (or, with ``se_sigma_db > 0``, when a uniform draw
``u < Pd(SE_k) = Phi(SE_k / sigma)``), and measured as ``h(x)`` of
:mod:`bot_env.models.measurement` plus noise ``sigma_b n_b`` (bearing, wrapped) and
``sigma_f n_f`` (frequency). ``n_b``, ``n_f`` (standard normal) and ``u`` are drawn by the env
at ``reset`` (so a seed fixes the episode whatever the actions) and passed in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bot_env.acoustics.sonar import PassiveSonar
from bot_env.models.measurement import NOMINAL_SOUND_SPEED, bearing_frequency, wrap


@njit(cache=True)
def noisy_measurements(targets, f0, carrier_xy, carrier_v, noise, std_b, std_f, sound_speed):
    """``wrap(h_b + std_b n_b)`` and ``h_f + std_f n_f`` of every target (n, K) (numba)."""
    n, k_n = targets.shape[0], targets.shape[1]
    bearing = np.empty((n, k_n))
    frequency = np.empty((n, k_n))
    s = np.empty(5)
    car = np.empty(4)
    h = np.empty(2)
    for i in range(n):
        car[0], car[1] = carrier_xy[i, 0], carrier_xy[i, 1]
        car[2], car[3] = carrier_v[i, 0], carrier_v[i, 1]
        for k in range(k_n):
            for c in range(4):
                s[c] = targets[i, k, c]
            s[4] = f0[k]
            bearing_frequency(s, car, sound_speed, h)
            bearing[i, k] = wrap(h[0] + std_b * noise[i, k, 0])
            frequency[i, k] = h[1] + std_f * noise[i, k, 1]
    return bearing, frequency


class PassiveSonarSensor:
    """The carrier's sonar: which targets it detects and what it measures of them.

    Parameters
    ----------
    equation : PassiveSonar
        The receiving sonar's equation terms (NL, DI, DT, signal-excess spread).
    source_levels : array_like, shape (K,)
        Source level of each target's tonal (dB re 1 uPa^2 @ 1 m).
    tonal_frequencies : array_like, shape (K,)
        Rest frequency of each target's tonal (Hz).
    bearing_std_deg : float
        Bearing noise standard deviation (deg).
    frequency_std_hz : float
        Frequency noise standard deviation (Hz).
    require_detection : bool
        If False every target is detected at every step (no measurement is ever missing).
    sound_speed : float
        Sound speed of the true Doppler shift (m/s).
    """

    def __init__(
        self,
        equation: PassiveSonar,
        source_levels: np.ndarray,
        tonal_frequencies: np.ndarray,
        bearing_std_deg: float,
        frequency_std_hz: float,
        require_detection: bool = True,
        sound_speed: float = NOMINAL_SOUND_SPEED,
    ) -> None:
        self.equation = equation
        self.tonal_frequencies = np.asarray(tonal_frequencies, dtype=float)
        self.bearing_std = math.radians(bearing_std_deg)
        self.frequency_std = float(frequency_std_hz)
        self.require_detection = bool(require_detection)
        self.sound_speed = float(sound_speed)
        # SE = SL - TL - (NL - DI) - DT: everything but TL is fixed per target
        self._se_offset = np.array(
            [float(equation.signal_excess(sl, 0.0)) for sl in np.asarray(source_levels, float)]
        )

    @property
    def n_targets(self) -> int:
        """Number of targets K."""
        return self._se_offset.size

    def signal_excess(self, tl_db: np.ndarray) -> np.ndarray:
        """Signal excess (dB, shape (..., K)) of each target's tonal for its loss ``tl_db``."""
        return self._se_offset - np.asarray(tl_db, dtype=float)

    def detect(self, signal_excess: np.ndarray, draws: np.ndarray) -> np.ndarray:
        """Which targets are detected (bool, the shape of ``signal_excess``; all if not required).

        Parameters
        ----------
        signal_excess : np.ndarray, shape (..., K)
            From :meth:`signal_excess` (dB).
        draws : np.ndarray, shape (..., K)
            Uniform [0, 1) draws, used only when ``se_sigma_db > 0``.
        """
        if not self.require_detection:
            return np.ones(np.shape(signal_excess), dtype=bool)
        if self.equation.se_sigma_db == 0.0:
            return signal_excess > 0.0
        return draws < self.equation.detection_probability(signal_excess)

    def measure_rows(
        self,
        carrier_xy: np.ndarray,
        carrier_vxy: np.ndarray,
        targets: np.ndarray,
        noise: np.ndarray,
        tonal_frequencies: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noisy bearings and frequencies of every target of n episodes (detected or not).

        Parameters
        ----------
        carrier_xy, carrier_vxy : np.ndarray, shape (n, 2)
            Carrier positions (m) and velocities (m/s).
        targets : np.ndarray, shape (n, K, 4)
            True target states (x, vx, y, vy).
        noise : np.ndarray, shape (n, K, 2)
            Standard-normal bearing and frequency noise.
        tonal_frequencies : np.ndarray, shape (K,), optional
            Rest frequencies of the K targets' tonals (default: the sensor's targets').

        Returns
        -------
        bearing, frequency : np.ndarray, shape (n, K)
            rad (clockwise from north, in [-pi, pi)) and Hz.
        """
        f0 = self.tonal_frequencies if tonal_frequencies is None else tonal_frequencies
        return noisy_measurements(
            np.ascontiguousarray(targets, dtype=float),
            np.ascontiguousarray(f0, dtype=float),
            np.ascontiguousarray(carrier_xy, dtype=float),
            np.ascontiguousarray(carrier_vxy, dtype=float),
            np.ascontiguousarray(noise, dtype=float),
            self.bearing_std,
            self.frequency_std,
            self.sound_speed,
        )
