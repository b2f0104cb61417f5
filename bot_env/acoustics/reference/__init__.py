"""A full-wave reference (wavenumber integration) to measure the PyRAM fields against."""

from bot_env.acoustics.reference.wavenumber_integration import (
    FluidHalfSpace,
    ReferenceField,
    ReferenceSettings,
    range_smoothed_tl,
    reference_field,
    wavenumber_integration,
)

__all__ = [
    "FluidHalfSpace",
    "ReferenceField",
    "ReferenceSettings",
    "range_smoothed_tl",
    "reference_field",
    "wavenumber_integration",
]
