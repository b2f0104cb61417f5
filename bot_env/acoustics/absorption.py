"""Volume absorption of sea water.

PyRAM models attenuation in the seabed only; absorption in the water is added to every field
here, explicitly, as ``alpha(f) * range``.
"""

from __future__ import annotations

import numpy as np


def thorp_db_per_km(frequency_hz: float | np.ndarray) -> np.ndarray:
    """Thorp's sea-water absorption coefficient, in its per-kilometre form.

    ``alpha = 3.3e-3 + 0.11 f^2/(1+f^2) + 44 f^2/(4100+f^2) + 3.0e-4 f^2`` dB/km with ``f`` in
    kHz (Jensen, Kuperman, Porter & Schmidt, *Computational Ocean Acoustics*, 2nd ed., 2011,
    eq. 1.47, after Thorp 1967, JASA 42, 270), not Thorp's original per-kiloyard constants.

    Parameters
    ----------
    frequency_hz : float or array
        Frequency in Hz (> 0).

    Returns
    -------
    np.ndarray
        Absorption in dB/km, same shape as the input.
    """
    f = np.asarray(frequency_hz, dtype=float) / 1000.0
    f2 = f * f
    return 3.3e-3 + 0.11 * f2 / (1.0 + f2) + 44.0 * f2 / (4100.0 + f2) + 3.0e-4 * f2


def absorption_db_per_m(model: str, frequency_hz: float) -> float:
    """Absorption (dB/m) of the named model (``"thorp"`` or ``"none"``) at ``frequency_hz``."""
    if model == "none":
        return 0.0
    if model == "thorp":
        return float(thorp_db_per_km(frequency_hz)) / 1000.0
    raise ValueError(f"volume_absorption: got {model!r}; allowed: 'thorp' or 'none'")
