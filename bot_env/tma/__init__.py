"""Onboard target-motion analysis: an Unscented Kalman filter on bearings and Doppler.

``TargetTracker`` tracks one target's (x, vx, y, vy, f0) from the carrier's measurements;
``TMAConfig`` holds its settings (the ``tma:`` block of a scenario).
"""

from bot_env.tma.config import TMAConfig
from bot_env.tma.tracker import (
    TargetLaw,
    TargetTracker,
    initial_state,
    measurement_function,
    process_model,
    repair_covariance,
    velocity_prior,
)

__all__ = [
    "TMAConfig",
    "TargetLaw",
    "TargetTracker",
    "initial_state",
    "measurement_function",
    "process_model",
    "repair_covariance",
    "velocity_prior",
]
