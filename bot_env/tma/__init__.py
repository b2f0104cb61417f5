"""Onboard target-motion analysis: Unscented Kalman filters on bearings and Doppler.

``FilterBank`` runs the TMA of many episodes at once (the envs' filter), ``TargetTracker`` one
target's; ``TMAConfig`` holds their settings (a scenario's ``tma:`` block).
"""

from bot_env.models.measurement import measurement_function
from bot_env.tma.bank import FilterBank
from bot_env.tma.config import TMAConfig
from bot_env.tma.model import process_model
from bot_env.tma.priors import TargetLaw, initial_state, velocity_prior
from bot_env.tma.repair import repair_covariance
from bot_env.tma.tracker import TargetTracker

__all__ = [
    "FilterBank",
    "TMAConfig",
    "TargetLaw",
    "TargetTracker",
    "initial_state",
    "measurement_function",
    "process_model",
    "repair_covariance",
    "velocity_prior",
]
