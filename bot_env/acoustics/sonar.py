"""The passive sonar equation.

Signal excess (dB), Urick, *Principles of Underwater Sound* (3rd ed., 1983), ch. 2 and 12::

    SE = SL - TL - (NL - DI) - DT

``SL``  source level of the radiating platform's tonal, dB re 1 uPa^2 at 1 m (in its band),
``TL``  transmission loss from source to receiver (dB, from the PyRAM field),
``NL``  ambient noise level in the receiver's processing band, dB re 1 uPa^2,
``DI``  directivity index of the receiving array (dB),
``DT``  detection threshold (dB) for the wanted detection and false-alarm probabilities.

A detection is declared when ``SE > 0``. With ``se_sigma_db > 0`` the signal excess is treated
as Gaussian with that standard deviation (fluctuating signal, Urick ch. 12.4), giving a
detection probability ``Pd = Phi(SE / sigma)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import ndtr

from bot_env.validation import as_float, check_keys


@dataclass(frozen=True)
class PassiveSonar:
    """A receiving passive sonar: noise, array gain and threshold (all dB).

    Attributes
    ----------
    noise_level : float
        Ambient noise in the processing band (dB re 1 uPa^2).
    directivity_index : float
        Array directivity index (dB, >= 0).
    detection_threshold : float
        Detection threshold (dB).
    se_sigma_db : float
        Standard deviation of the signal excess for the detection probability (dB); 0 means a
        deterministic detector (Pd is 0 or 1).
    """

    noise_level: float
    directivity_index: float
    detection_threshold: float
    se_sigma_db: float = 0.0

    @classmethod
    def from_dict(cls, spec: Any, field: str = "sonar") -> PassiveSonar:
        """Build from a YAML mapping, validating units and ranges."""
        d = check_keys(
            spec,
            field,
            required=["noise_level", "directivity_index", "detection_threshold"],
            optional=["se_sigma_db"],
        )
        return cls(
            noise_level=as_float(
                d["noise_level"], f"{field}.noise_level", ge=0, le=160, unit="dB re 1 uPa^2"
            ),
            directivity_index=as_float(
                d["directivity_index"], f"{field}.directivity_index", ge=0, le=40, unit="dB"
            ),
            detection_threshold=as_float(
                d["detection_threshold"], f"{field}.detection_threshold", ge=-40, le=60, unit="dB"
            ),
            se_sigma_db=as_float(
                d.get("se_sigma_db", 0.0), f"{field}.se_sigma_db", ge=0, le=30, unit="dB"
            ),
        )

    def signal_excess(self, source_level: float, tl: np.ndarray | float) -> np.ndarray:
        """SE = SL - TL - (NL - DI) - DT in dB, for a source level (dB re 1 uPa^2 @ 1 m)."""
        noise = self.noise_level - self.directivity_index
        return source_level - np.asarray(tl, dtype=float) - noise - self.detection_threshold

    def detection_probability(self, signal_excess: np.ndarray | float) -> np.ndarray:
        """Pd = Phi(SE / sigma), or the indicator of SE > 0 when ``se_sigma_db`` is 0."""
        se = np.asarray(signal_excess, dtype=float)
        if self.se_sigma_db == 0.0:
            return (se > 0.0).astype(float)
        return ndtr(se / self.se_sigma_db)
