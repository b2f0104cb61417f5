"""Independent full-wave references for range-independent oceans (not used to make fields).

:mod:`bot_env.acoustics.reference.wavenumber_integration` is a wavenumber-integration
(fast-field) solver, written to measure the PyRAM fields against, not to replace them.
"""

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
