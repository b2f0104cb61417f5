"""The carrier's passive sonar as a sensor: detection, then a bearing and a frequency.

One module for the role Stone Soup calls a *sensor* (a measurement model plus a detection
model). The env draws the carrier's measurements with :meth:`PassiveSonarSensor.observe`
(every target at once; :meth:`PassiveSonarSensor.measure` is one target: a
:class:`Measurement`, or None when it is not detected) and
:meth:`PassiveSonarSensor.measure_rows` (the states of many episodes at once). The noise-free
part is the measurement model ``h(x)`` of :mod:`bot_env.models.measurement`, the one the
onboard UKF updates with.

Measurement of target ``k`` by a carrier at ``c`` moving at ``v_c``:

* detection: ``SE_k = SL_k - TL_k - (NL - DI) - DT > 0`` (deterministic) or, with
  ``se_sigma_db > 0``, a uniform draw ``u < Pd(SE_k) = Phi(SE_k / sigma)``;
* bearing ``atan2(dx, dy) + sigma_b n_b`` wrapped to [-pi, pi) (rad, clockwise from north);
* frequency ``f0_k (1 - rdot / c_s) + sigma_f n_f`` (Hz), the Doppler-shifted tonal.

``n_b``, ``n_f`` are standard normal and ``u`` uniform on [0, 1): the env draws all of them at
``reset`` (so a seed fixes the episode whatever the actions) and passes them in.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bot_env.acoustics.sonar import PassiveSonar
from bot_env.models.geometry import NOMINAL_SOUND_SPEED, wrap_angle
from bot_env.models.measurement import measure_rows


class Measurement(NamedTuple):
    """One detection's measurement: bearing (rad, clockwise from north) and frequency (Hz)."""

    bearing: float
    frequency: float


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
        """Signal excess (dB, shape (K,)) of each target's tonal for its loss ``tl_db`` (K,)."""
        return self._se_offset - np.asarray(tl_db, dtype=float)

    def detect(self, signal_excess: np.ndarray, draws: np.ndarray) -> np.ndarray:
        """Which targets are detected (bool, shape (K,)).

        Parameters
        ----------
        signal_excess : np.ndarray, shape (K,)
            From :meth:`signal_excess` (dB).
        draws : np.ndarray, shape (K,)
            Uniform [0, 1) draws, used only when ``se_sigma_db > 0``.
        """
        if not self.require_detection:
            return np.ones(self.n_targets, dtype=bool)
        if self.equation.se_sigma_db == 0.0:
            return signal_excess > 0.0
        return draws < self.equation.detection_probability(signal_excess)

    def measure(
        self,
        carrier_xy: np.ndarray,
        carrier_vxy: np.ndarray,
        target: np.ndarray,
        k: int,
        tl_db: float,
        noise: np.ndarray,
        draw: float = 0.0,
    ) -> Measurement | None:
        """What the carrier hears of target ``k``: its measurement, or None if not detected.

        Parameters
        ----------
        carrier_xy, carrier_vxy : np.ndarray, shape (2,)
            Carrier position (m) and velocity (m/s).
        target : np.ndarray, shape (4,)
            The target's true state (x, vx, y, vy) in m and m/s.
        k : int
            The target's index (its source level and tonal frequency).
        tl_db : float
            Loss from the target to the carrier (dB), ``C^W``.
        noise : np.ndarray, shape (2,)
            Standard-normal draws of the bearing and frequency noise.
        draw : float
            Uniform [0, 1) detection draw (used only when ``se_sigma_db > 0``).
        """
        se = self._se_offset[k] - float(tl_db)
        if not bool(self._detect_one(se, draw)):
            return None
        return self._measurement(carrier_xy, carrier_vxy, target, k, noise)

    def _detect_one(self, se: float, draw: float) -> bool:
        if not self.require_detection:
            return True
        if self.equation.se_sigma_db == 0.0:
            return se > 0.0
        return bool(draw < self.equation.detection_probability(se))

    def _measurement(
        self,
        carrier_xy: np.ndarray,
        carrier_vxy: np.ndarray,
        target: np.ndarray,
        k: int,
        noise: np.ndarray,
    ) -> Measurement:
        """The noisy bearing and frequency of a detected target (see the module docstring)."""
        b, f = self.measure_rows(
            np.asarray(carrier_xy, dtype=float)[None],
            np.asarray(carrier_vxy, dtype=float)[None],
            np.asarray(target, dtype=float)[None, None],
            np.asarray(noise, dtype=float)[None, None],
            tonal_frequencies=self.tonal_frequencies[[k]],
        )
        return Measurement(float(b[0, 0]), float(f[0, 0]))

    def measure_rows(
        self,
        carrier_xy: np.ndarray,
        carrier_vxy: np.ndarray,
        targets: np.ndarray,
        noise: np.ndarray,
        tonal_frequencies: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noisy bearings and frequencies of every target of n episodes (detected or not).

        ``wrap(h_b + sigma_b n_b)`` and ``h_f + sigma_f n_f`` with ``h`` the measurement model
        (:func:`bot_env.models.measurement.bearing_frequency`) of each true state.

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
        n, k = targets.shape[0], targets.shape[1]
        f0 = self.tonal_frequencies if tonal_frequencies is None else tonal_frequencies
        states = np.empty((n, k, 5))
        states[..., :4] = targets
        states[..., 4] = f0
        car = np.empty((n, k, 4))
        car[..., :2] = carrier_xy[:, None, :]
        car[..., 2:] = carrier_vxy[:, None, :]
        h = measure_rows(states.reshape(-1, 5), car.reshape(-1, 4), self.sound_speed)
        h = h.reshape(n, k, 2)
        b = wrap_angle(h[..., 0] + self.bearing_std * noise[..., 0])
        f = h[..., 1] + self.frequency_std * noise[..., 1]
        return b, f

    def observe(
        self,
        carrier_xy: np.ndarray,
        carrier_vxy: np.ndarray,
        targets: np.ndarray,
        tl_db: np.ndarray,
        noise: np.ndarray,
        draws: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, list[Measurement | None]]:
        """One scan: signal excess, detections and the measurements of the detected targets.

        Parameters
        ----------
        carrier_xy, carrier_vxy : np.ndarray, shape (2,)
            Carrier position (m) and velocity (m/s).
        targets : np.ndarray, shape (K, 4)
            True target states.
        tl_db : np.ndarray, shape (K,)
            Loss from each target to the carrier (dB), ``C^W``.
        noise : np.ndarray, shape (K, 2)
            Standard-normal measurement noise draws.
        draws : np.ndarray, shape (K,)
            Uniform detection draws.

        Returns
        -------
        signal_excess : np.ndarray, shape (K,)
        detected : np.ndarray of bool, shape (K,)
        measurements : list of Measurement or None
            None where the target was not detected.
        """
        se = self.signal_excess(tl_db)
        detected = self.detect(se, draws)
        measurements: list[Measurement | None] = [
            self._measurement(carrier_xy, carrier_vxy, targets[k], k, noise[k])
            if detected[k]
            else None
            for k in range(self.n_targets)
        ]
        return se, detected, measurements
