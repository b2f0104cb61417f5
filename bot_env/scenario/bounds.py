"""The physical bounds a scenario is validated against (``docs/validation.md``).

What the physics or the cost forbid: every value of a scenario that passes stays a finite
float through a whole mission. The sections' own checks are in
:mod:`bot_env.scenario.sections`; PyRAM's limits on a field's memory and time are in
:mod:`bot_env.acoustics.run_estimate`.
"""

from __future__ import annotations

from typing import Any

#: largest |coordinate| (m) of the area and of a target's initial mean position: 10,000 km,
#: beyond any ocean basin. With the speed and standard-deviation bounds below, every range, TL,
#: cost and reward of a mission stays a finite float
MAX_COORDINATE_M = 1e7
#: largest |vx|, |vy| (m/s) of a target's initial mean velocity (about 200 kn)
MAX_TARGET_SPEED_MPS = 100.0
#: largest standard deviation (m) of a target's initial position, per axis (1000 km)
MAX_POSITION_STD_M = 1e6
#: largest standard deviation (m/s) of a target's initial velocity, per axis
MAX_VELOCITY_STD_MPS = 50.0
#: ``time_step`` (s): a sonar integration period from 1 ms (shorter than any bearing or
#: frequency-line tracker integrates) to 1 h. The carrier's velocity is its lattice move over
#: the time step: at 3.8e-303 s a 100 m move is 2.6e304 m/s and the Doppler shift overflows
#: to -inf (issue 24); at 1 ms the largest move (1e5 m) is 1e8 m/s, a finite shift
MIN_TIME_STEP_S = 1e-3
MAX_TIME_STEP_S = 3600.0
#: largest ``reward_scale``: a step's reward stays within float32 range (SB3 stores rewards as
#: float32) for any cost below 1e35 dB
MAX_REWARD_SCALE = 1e3
#: tonal and radiated frequencies (Hz): the passive-sonar band PyRAM is run in here
MIN_FREQUENCY_HZ = 10.0
MAX_FREQUENCY_HZ = 20_000.0
#: bounds the scenario adds to the ``tma`` block (on top of ``TMAConfig``'s own): each keeps
#: the filter's arithmetic finite. filterpy's sigma points divide by alpha^2 (5 + kappa)
TMA_BOUNDS: dict[str, dict[str, Any]] = {
    "alpha": {"ge": 1e-3, "le": 1},
    "beta": {"ge": 0, "le": 100},
    "kappa": {"gt": -5, "le": 100},
    "frequency_std_hz": {"gt": 0, "le": 100, "unit": "Hz"},
    "sigma_eps": {"ge": 0, "le": 1, "unit": "m/s^2"},
    "f0_drift_std_hz": {"ge": 0, "le": 10, "unit": "Hz per step"},
    "prior_range_m": {"gt": 0, "le": MAX_COORDINATE_M, "unit": "m"},
    "prior_range_std_m": {"gt": 0, "le": MAX_COORDINATE_M, "unit": "m"},
    "prior_speed_std_mps": {"gt": 0, "le": 100, "unit": "m/s"},
    "prior_f0_std_hz": {"gt": 0, "le": 1000, "unit": "Hz"},
    "sound_speed": {"ge": 1000, "le": 2000, "unit": "m/s"},
    "reinit_inflation": {"ge": 1, "le": 1000},
}
