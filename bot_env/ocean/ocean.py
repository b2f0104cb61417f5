"""The ocean: water column, sea floor, seabed and volume absorption, loaded from YAML.

An ocean file looks like ``configs/oceans/temperate.yaml``::

    name: temperate
    description: ...
    reference: ...
    water_depth: 2000.0          # m, flat floor; or `bathymetry: [[range_m, depth_m], ...]`
    sound_speed: {kind: thermocline, ...}
    seabed: {sound_speed: 1650.0, density: 1.9, attenuation: 0.8}
    volume_absorption: thorp     # or none

Units: metres, m/s, g/cm^3, dB per wavelength (seabed attenuation).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bot_env.ocean.sound_speed import SoundSpeedProfile, parse_sound_speed
from bot_env.paths import config_dir
from bot_env.validation import ConfigError, as_choice, as_float, as_float_array, check_keys, fail

ABSORPTION_MODELS = ("none", "thorp")


def thorp_db_per_km(frequency_hz: float | np.ndarray) -> np.ndarray:
    """Thorp's sea-water absorption coefficient, in its per-kilometre form.

    PyRAM models attenuation in the seabed only: every field adds ``alpha(f) * range``.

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


@dataclass(frozen=True)
class Seabed:
    """A homogeneous fluid sediment half-space.

    Attributes
    ----------
    sound_speed : float
        Compressional speed (m/s).
    density : float
        Density (g/cm^3).
    attenuation : float
        Compressional attenuation (dB per wavelength).
    """

    sound_speed: float
    density: float
    attenuation: float

    @classmethod
    def from_dict(cls, spec: Any, field: str = "seabed") -> Seabed:
        """Build and validate a seabed from its YAML mapping (the ocean's ``seabed``).

        Raises
        ------
        ConfigError
            Naming the field, the bad value and what is allowed.
        """
        sb = check_keys(spec, field, required=["sound_speed", "density", "attenuation"])
        return cls(
            sound_speed=as_float(
                sb["sound_speed"], f"{field}.sound_speed", ge=1000, le=6000, unit="m/s"
            ),
            density=as_float(sb["density"], f"{field}.density", gt=0, le=5, unit="g/cm^3"),
            attenuation=as_float(
                sb["attenuation"], f"{field}.attenuation", ge=0, le=10, unit="dB/wavelength"
            ),
        )


@dataclass(frozen=True)
class Ocean:
    """Everything about the sea that determines a transmission-loss field.

    Attributes
    ----------
    name : str
        Short name (the YAML file's stem for the shipped oceans).
    sound_speed : SoundSpeedProfile
        Range-independent sound speed profile, defined down to the deepest floor.
    bathymetry : np.ndarray, shape (B, 2)
        (range m, depth m) pairs of the sea floor; one row means a flat floor.
    seabed : Seabed
        Sediment half-space below the floor.
    volume_absorption : str
        ``"thorp"`` to add Thorp's sea-water absorption to every field, or ``"none"``.
    description, reference : str
        Free text: what this ocean is and where its numbers come from.
    """

    name: str
    sound_speed: SoundSpeedProfile
    bathymetry: np.ndarray
    seabed: Seabed
    volume_absorption: str = "thorp"
    description: str = ""
    reference: str = ""

    @property
    def is_range_independent(self) -> bool:
        """True if the floor is flat, so that acoustic reciprocity holds between depths."""
        return bool(np.ptp(self.bathymetry[:, 1]) == 0.0)

    @property
    def max_depth(self) -> float:
        """Deepest floor depth (m) anywhere along range."""
        return float(self.bathymetry[:, 1].max())

    @property
    def min_depth(self) -> float:
        """Shallowest floor depth (m) anywhere along range."""
        return float(self.bathymetry[:, 1].min())

    def water_depth(self, range_m: np.ndarray | float) -> np.ndarray:
        """Depth of the sea floor (m) at the given ranges (m) from the source."""
        b = self.bathymetry
        return np.interp(range_m, b[:, 0], b[:, 1])

    def key(self) -> dict[str, Any]:
        """A canonical, JSON-ready description of everything physical (for cache keys)."""
        return {
            "ssp_depths": np.round(self.sound_speed.depths, 6).tolist(),
            "ssp_speeds": np.round(self.sound_speed.speeds, 6).tolist(),
            "bathymetry": np.round(self.bathymetry, 6).tolist(),
            "seabed": [self.seabed.sound_speed, self.seabed.density, self.seabed.attenuation],
            "volume_absorption": self.volume_absorption,
        }

    @classmethod
    def from_dict(cls, spec: Any, field: str = "ocean") -> Ocean:
        """Build and validate an ocean from its YAML mapping.

        Raises
        ------
        ConfigError
            Naming the field, the bad value and what is allowed.
        """
        d = check_keys(
            spec,
            field,
            required=["name", "sound_speed", "seabed"],
            optional=["description", "reference", "water_depth", "bathymetry", "volume_absorption"],
        )
        bathy = _parse_bathymetry(d, field)
        profile = parse_sound_speed(
            d["sound_speed"], float(bathy[:, 1].max()), f"{field}.sound_speed"
        )
        seabed = Seabed.from_dict(d["seabed"], f"{field}.seabed")
        absorption = as_choice(
            d.get("volume_absorption", "thorp"), f"{field}.volume_absorption", ABSORPTION_MODELS
        )
        for text in ("name", "description", "reference"):
            if text in d and not isinstance(d[text], str):
                raise fail(f"{field}.{text}", d[text], "a string")
        return cls(
            name=d["name"],
            sound_speed=profile,
            bathymetry=bathy,
            seabed=seabed,
            volume_absorption=absorption,
            description=d.get("description", ""),
            reference=d.get("reference", ""),
        )


def _parse_bathymetry(d: dict[str, Any], field: str) -> np.ndarray:
    """The floor, ``[[range_m, depth_m], ...]``: from ``water_depth`` (flat) or ``bathymetry``."""
    if ("water_depth" in d) == ("bathymetry" in d):
        raise ConfigError(
            f"{field}: give exactly one of 'water_depth' (flat floor, m) or "
            "'bathymetry' ([[range_m, depth_m], ...])"
        )
    if "water_depth" in d:
        depth = as_float(d["water_depth"], f"{field}.water_depth", gt=0, le=11000, unit="m")
        bathy = np.array([[0.0, depth]])
    else:
        bathy = as_float_array(d["bathymetry"], f"{field}.bathymetry", ndim=2)
        if bathy.shape[1] != 2:
            raise fail(f"{field}.bathymetry", d["bathymetry"], "rows of [range_m, depth_m]")
        if bathy[0, 0] != 0.0 or np.any(np.diff(bathy[:, 0]) <= 0):
            raise fail(
                f"{field}.bathymetry",
                bathy[:, 0].tolist(),
                "ranges starting at 0 m and strictly increasing",
            )
        if np.any(bathy[:, 1] <= 0) or np.any(bathy[:, 1] > 11000):
            raise fail(f"{field}.bathymetry", bathy[:, 1].tolist(), "depths in (0, 11000] m")
    return bathy


def shipped_oceans() -> list[str]:
    """Names of the oceans shipped in ``configs/oceans``."""
    return sorted(p.stem for p in (config_dir() / "oceans").glob("*.yaml"))


def load_ocean(name_or_path: str | Path | Ocean) -> Ocean:
    """Load an ocean by shipped name (``"temperate"``, ``"munk"``) or from a YAML path.

    Raises
    ------
    ConfigError
        If the name is unknown (listing the shipped ones), the file is missing or not YAML,
        or any value is invalid.
    """
    if isinstance(name_or_path, Ocean):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith((".yaml", ".yml")) or path.exists()):
        path = config_dir() / "oceans" / f"{text}.yaml"
        if not path.exists():
            raise fail(
                "ocean", text, f"a shipped ocean {shipped_oceans()} or a path to a YAML file"
            )
    if not path.exists():
        raise fail("ocean", text, "an existing YAML file")
    try:
        spec = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"ocean: {path} is not valid YAML: {err}") from None
    return Ocean.from_dict(spec, field=f"ocean[{path.name}]")
