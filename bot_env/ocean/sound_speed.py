"""Sound speed profiles c(z) of the water column.

Three kinds, chosen in YAML by ``kind``:

``munk``
    The canonical deep-water profile of Munk (1974), *J. Acoust. Soc. Am.* 55, 220-226, in the
    form of Jensen, Kuperman, Porter & Schmidt, *Computational Ocean Acoustics* (2nd ed., 2011),
    eq. (5.140): ``c(z) = c_axis [1 + eps (eta - 1 + exp(-eta))]``, ``eta = 2 (z - z_axis) / B``.
``thermocline``
    A temperate profile, piecewise linear: a surface mixed layer whose speed rises with pressure,
    a main thermocline where it falls to a minimum, and a deep isothermal layer where it rises
    again with pressure. The shape is the textbook mid-latitude profile (Urick, *Principles of
    Underwater Sound*, 3rd ed., 1983, fig. 5.6; Jensen et al. 2011, fig. 1.2); the pressure
    gradient of about 0.016 1/s is the isothermal value of Mackenzie's equation.
``table``
    Depth / speed pairs given by the user, linearly interpolated.

All depths in metres (positive down), all speeds in m/s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bot_env.validation import ConfigError, as_choice, as_float, as_float_array, check_keys, fail

SOUND_SPEED_KINDS = ("munk", "thermocline", "table")


@dataclass(frozen=True)
class SoundSpeedProfile:
    """A range-independent sound speed profile sampled at depth points.

    Attributes
    ----------
    depths : np.ndarray, shape (K,)
        Strictly increasing depths in m, starting at 0.
    speeds : np.ndarray, shape (K,)
        Sound speed in m/s at those depths; linear in between.
    kind : str
        Where the profile came from (``munk``, ``thermocline`` or ``table``).
    """

    depths: np.ndarray
    speeds: np.ndarray
    kind: str

    def speed(self, depth_m: np.ndarray | float) -> np.ndarray:
        """Sound speed (m/s) at the given depths (m), linear between samples."""
        return np.interp(depth_m, self.depths, self.speeds)

    @property
    def max_depth(self) -> float:
        """Deepest depth (m) at which the profile is defined."""
        return float(self.depths[-1])


def munk_profile(
    max_depth: float,
    *,
    axis_depth: float = 1300.0,
    scale_depth: float = 1300.0,
    axis_speed: float = 1500.0,
    epsilon: float = 0.00737,
    step: float = 10.0,
) -> SoundSpeedProfile:
    """Munk's canonical profile sampled every ``step`` metres from 0 to ``max_depth``."""
    z = np.arange(0.0, max_depth + 0.5 * step, step)
    z[-1] = max_depth
    eta = 2.0 * (z - axis_depth) / scale_depth
    c = axis_speed * (1.0 + epsilon * (eta - 1.0 + np.exp(-eta)))
    return SoundSpeedProfile(z, c, "munk")


def thermocline_profile(
    max_depth: float,
    *,
    surface_speed: float,
    mixed_layer_depth: float,
    mixed_layer_gradient: float,
    thermocline_depth: float,
    thermocline_bottom_speed: float,
    deep_gradient: float,
) -> SoundSpeedProfile:
    """Piecewise-linear mixed layer / thermocline / deep isothermal profile.

    Parameters
    ----------
    max_depth : float
        Deepest depth of the profile (m): the sea floor.
    surface_speed : float
        Speed at the surface (m/s).
    mixed_layer_depth : float
        Bottom of the mixed layer (m).
    mixed_layer_gradient : float
        dc/dz in the mixed layer (1/s), positive: a surface duct.
    thermocline_depth : float
        Bottom of the thermocline (m), where the speed reaches ``thermocline_bottom_speed``.
    thermocline_bottom_speed : float
        Speed at the bottom of the thermocline (m/s).
    deep_gradient : float
        dc/dz below the thermocline (1/s).
    """
    c_ml = surface_speed + mixed_layer_gradient * mixed_layer_depth
    z = [0.0, mixed_layer_depth, thermocline_depth, max_depth]
    c = [
        surface_speed,
        c_ml,
        thermocline_bottom_speed,
        thermocline_bottom_speed + deep_gradient * (max_depth - thermocline_depth),
    ]
    return SoundSpeedProfile(np.array(z), np.array(c), "thermocline")


def _parse_munk(spec: dict, water_depth: float, field: str) -> SoundSpeedProfile:
    d = check_keys(
        spec,
        field,
        required=["kind"],
        optional=["axis_depth", "scale_depth", "axis_speed", "epsilon"],
    )
    return munk_profile(
        water_depth,
        axis_depth=as_float(d.get("axis_depth", 1300.0), f"{field}.axis_depth", gt=0, unit="m"),
        scale_depth=as_float(d.get("scale_depth", 1300.0), f"{field}.scale_depth", gt=0, unit="m"),
        axis_speed=as_float(
            d.get("axis_speed", 1500.0), f"{field}.axis_speed", ge=1300, le=1800, unit="m/s"
        ),
        epsilon=as_float(d.get("epsilon", 0.00737), f"{field}.epsilon", gt=0, lt=0.1),
    )


def _parse_thermocline(spec: dict, water_depth: float, field: str) -> SoundSpeedProfile:
    keys = [
        "surface_speed",
        "mixed_layer_depth",
        "mixed_layer_gradient",
        "thermocline_depth",
        "thermocline_bottom_speed",
        "deep_gradient",
    ]
    d = check_keys(spec, field, required=["kind", *keys])
    ml = as_float(d["mixed_layer_depth"], f"{field}.mixed_layer_depth", ge=0, unit="m")
    tc = as_float(d["thermocline_depth"], f"{field}.thermocline_depth", gt=ml, unit="m")
    if tc >= water_depth:
        raise fail(f"{field}.thermocline_depth", tc, f"< the water depth {water_depth:g} m")
    return thermocline_profile(
        water_depth,
        surface_speed=as_float(
            d["surface_speed"], f"{field}.surface_speed", ge=1300, le=1800, unit="m/s"
        ),
        mixed_layer_depth=ml,
        mixed_layer_gradient=as_float(
            d["mixed_layer_gradient"], f"{field}.mixed_layer_gradient", ge=-1, le=1, unit="1/s"
        ),
        thermocline_depth=tc,
        thermocline_bottom_speed=as_float(
            d["thermocline_bottom_speed"],
            f"{field}.thermocline_bottom_speed",
            ge=1300,
            le=1800,
            unit="m/s",
        ),
        deep_gradient=as_float(
            d["deep_gradient"], f"{field}.deep_gradient", ge=-1, le=1, unit="1/s"
        ),
    )


def _parse_table(spec: dict, water_depth: float, field: str) -> SoundSpeedProfile:
    d = check_keys(spec, field, required=["kind", "depths", "speeds"])
    z = as_float_array(d["depths"], f"{field}.depths", min_len=2)
    c = as_float_array(d["speeds"], f"{field}.speeds", min_len=2)
    if z.shape != c.shape:
        raise ConfigError(
            f"{field}: 'depths' has {z.size} values but 'speeds' has {c.size}; "
            "allowed: the same number of each"
        )
    if z[0] != 0.0:
        raise fail(f"{field}.depths[0]", float(z[0]), "0 (the profile starts at the surface)")
    if np.any(np.diff(z) <= 0):
        raise fail(f"{field}.depths", z.tolist(), "strictly increasing depths")
    profile = SoundSpeedProfile(z, c, "table")
    if profile.max_depth < water_depth:
        raise fail(
            f"{field}.depths",
            f"deepest {profile.max_depth:g} m",
            f"a profile reaching the sea floor (>= {water_depth:g} m)",
        )
    return profile


def parse_sound_speed(spec: Any, water_depth: float, field: str) -> SoundSpeedProfile:
    """Build a profile from its YAML description and check it covers ``water_depth``.

    Raises
    ------
    ConfigError
        Naming the offending field, for unknown kinds or keys, non-physical speeds
        (outside 1300-1800 m/s), non-increasing depths, or a profile that does not reach
        the sea floor.
    """
    if not isinstance(spec, dict) or "kind" not in spec:
        raise fail(field, spec, f"a mapping with 'kind' in {list(SOUND_SPEED_KINDS)}")
    kind = as_choice(spec["kind"], f"{field}.kind", SOUND_SPEED_KINDS)
    parse = {"munk": _parse_munk, "thermocline": _parse_thermocline}.get(kind, _parse_table)
    profile = parse(spec, water_depth, field)
    bad = (profile.speeds < 1300) | (profile.speeds > 1800)
    if np.any(bad):
        raise fail(
            f"{field}", f"speed {profile.speeds[bad][0]:.1f} m/s", "sea-water speeds 1300-1800 m/s"
        )
    return profile
