"""Ocean description: sound speed profiles, bathymetry and seabed."""

from bot_env.ocean.ocean import Ocean, Seabed, load_ocean, shipped_oceans
from bot_env.ocean.sound_speed import SoundSpeedProfile, munk_profile, thermocline_profile

__all__ = [
    "Ocean",
    "Seabed",
    "SoundSpeedProfile",
    "load_ocean",
    "munk_profile",
    "shipped_oceans",
    "thermocline_profile",
]
