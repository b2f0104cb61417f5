"""Issue 13, fuzzed: any scenario either fails to load with a one-line error naming its field,
or runs to its end with finite observations and rewards.

Only fields that leave the TL fields unchanged are drawn (time step, horizon, the carrier's
course, lattice and limits, the targets' laws, the sonar's noise, the TMA settings, the cost,
the reward scale, the area): the fields of the two bases are computed once (coarse acoustics,
cheap), and PyRAM is then patched to fail, so that no example can start a new run. The
acoustics fields are checked for their errors only, in ``test_scenario_validation.py``.
"""

from __future__ import annotations

import copy
import re
import warnings
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from bot_env.acoustics import pyram_solver
from bot_env.envs.bot_env import BOTEnv
from bot_env.scenario import SCENARIO_OPTIONAL, SCENARIO_REQUIRED, load_scenario, read_scenario_dict
from bot_env.validation import ConfigError

COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    }
}
BASES = ("scenario1", "scenario3")  # known state, depth control / TMA, 3-D control
#: the top-level keys an error may name first (a field path starts with one of them)
ROOTS = set(SCENARIO_REQUIRED) | set(SCENARIO_OPTIONAL) | {"scenario"}
FIELD_PATH = re.compile(r"^([A-Za-z_]\w*)(?:[.\[][\w.\[\], ]*)?: ")
FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,  # the same examples in every run (CI)
    database=None,
    phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink),  # no slow "explain"
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.fixture(scope="module")
def no_new_fields():
    """Compute the bases' fields once, then make any PyRAM run an error."""
    for base in BASES:
        BOTEnv(base, **COARSE)

    def refuse(*args, **kwargs):
        raise AssertionError("a fuzzed field changed the TL fields (a new PyRAM run)")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pyram_solver, "_run", refuse)
        yield


# ---- strategies: mostly plausible values, some edge values of every kind ---------------------

EDGES = st.sampled_from(
    [0, -1, 0.5, 2.5, 1e-300, 1e300, -1e300, float("nan"), float("inf"), "1.0", "", True, None, [1]]
)


def mostly(inside: st.SearchStrategy, edgy: bool) -> st.SearchStrategy:
    """``inside``; with ``edgy``, an edge value one time in eight."""
    return st.one_of(*[inside] * 7, EDGES) if edgy else inside


def scenario_overrides(edgy: bool) -> st.SearchStrategy:
    """Overrides of the fields that leave the TL fields unchanged (plausible ranges)."""

    def number(lo: float, hi: float) -> st.SearchStrategy:
        return mostly(st.floats(lo, hi, allow_nan=False), edgy)

    def integer(lo: int, hi: int) -> st.SearchStrategy:
        return mostly(st.integers(lo, hi), edgy)

    def vector(*ranges: tuple[float, float]) -> st.SearchStrategy:
        return mostly(st.tuples(*(number(lo, hi) for lo, hi in ranges)).map(list), edgy)

    manoeuvre = st.fixed_dictionaries(
        {
            "start_step": integer(0, 60),
            "duration_steps": integer(1, 6),
            "turn_rate_deg_per_step": number(-120, 120),
        }
    )
    carrier = st.fixed_dictionaries(
        {},
        optional={
            "speed": number(0, 25),
            "heading_deg": number(-360, 360),
            "position": vector((-30_000, 30_000), (-30_000, 30_000), (20, 800)),
            "manoeuvres": st.lists(manoeuvre, max_size=2),
            "lattice": st.fixed_dictionaries(
                {
                    "step": vector((1, 300), (1, 300), (1, 100)),
                    "half_width": st.tuples(integer(0, 2), integer(0, 2), integer(0, 3)).map(list),
                }
            ),
            "surface_margin": number(0, 200),
            "bottom_margin": number(0, 500),
            "max_operating_depth": number(10, 1500),
            "source_level": number(0, 250),
        },
    )
    target = st.fixed_dictionaries(
        {},
        optional={
            "initial_mean": vector((-40_000, 40_000), (-30, 30), (-40_000, 40_000), (-30, 30)),
            "initial_std": vector((0, 5000), (0, 10), (0, 5000), (0, 10)),
            "sigma_eps": number(0, 0.1),
            "source_level": number(0, 250),
        },
    )
    sonar = st.fixed_dictionaries(
        {},
        optional={
            "noise_level": number(0, 160),
            "detection_threshold": number(-40, 60),
            "bearing_std_deg": number(0.01, 30),
            "frequency_std_hz": number(0.001, 2),
            "se_sigma_db": number(0, 30),
            "require_detection": mostly(st.booleans(), edgy),
        },
    )
    tma = st.fixed_dictionaries(
        {},
        optional={
            "alpha": number(1e-3, 1),
            "beta": number(0, 10),
            "kappa": number(-4, 10),
            "prior_range_m": st.one_of(st.just("auto"), number(1, 50_000)),
            "prior_speed_std_mps": number(0.01, 50),
            "prior_f0_std_hz": number(0.01, 20),
            "f0_drift_std_hz": number(0, 0.1),
            "sigma_eps": number(0, 0.1),
            "nis_window": integer(0, 8),
            "reinit_window": integer(3, 12),
            "reinit_inflation": number(1, 100),
        },
    )
    cost = st.one_of(
        st.fixed_dictionaries({"kind": st.just("detection")}),
        st.fixed_dictionaries(
            {"kind": st.just("detect_and_hide")},
            optional={
                "epsilon": number(0.01, 1),
                "low_db": number(0, 200),
                "high_db": number(0, 300),
            },
        ),
    )
    area = st.fixed_dictionaries(
        {},
        optional={
            "x": vector((-60_000, -1), (1, 60_000)),
            "y": vector((-60_000, -1), (1, 60_000)),
        },
    )
    return st.fixed_dictionaries(
        {},
        optional={
            "time_step": number(1, 900),
            "horizon_steps": integer(1, 50),
            "prefix_steps": integer(0, 30),
            "reward_scale": number(1e-6, 100),
            "carrier": carrier,
            "targets": target,  # merged into the base's first target by build()
            "sonar": sonar,
            "tma": tma,
            "cost": cost,
            "area": area,
        },
    )


def build(base: str, drawn: dict) -> dict:
    """The overrides for ``base`` (the drawn target merged into its own first target)."""
    out = copy.deepcopy(drawn)
    if "targets" in out:
        first = copy.deepcopy(read_scenario_dict(base)["targets"][0])
        out["targets"] = [{**first, **out["targets"]}]
    return {**out, **COARSE}


def check_error(err: ConfigError) -> None:
    msg = str(err)
    assert "\n" not in msg, msg
    m = FIELD_PATH.match(msg)
    assert m is not None and m.group(1) in ROOTS, f"no field named first: {msg!r}"


def run_to_the_end(env: BOTEnv, seed: int) -> None:
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    box = env.observation_space
    steps = 0
    done = False
    while not done:
        assert np.all(np.isfinite(obs)) and box.contains(obs), obs
        mask = info["action_mask"]
        assert mask.any()
        obs, reward, done, trunc, info = env.step(int(rng.choice(np.flatnonzero(mask))))
        assert not trunc and np.isfinite(reward) and np.isfinite(info["cost"])
        steps += 1
    assert steps == env.scenario.horizon_steps
    assert np.all(np.isfinite(obs))


def check(base: str, drawn: dict, seed: int) -> str:
    """Loading fails cleanly, or the mission runs to its end with finite numbers.

    Returns ``"refused"`` or ``"ran"`` (the fuzz tests count them).
    """
    try:
        scenario = load_scenario(base, build(base, drawn))
    except ConfigError as err:
        check_error(err)
        event(f"refused: {str(err).split(':')[0]}")
        return "refused"
    event("ran to the end")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # replaced moves, clipped estimates
        run_to_the_end(BOTEnv(scenario), seed)
    return "ran"


def fuzz(edgy: bool) -> Counter:
    """Run the fuzz's examples (edge values or only plausible ones); how many ran, were refused."""
    counts: Counter = Counter()

    @FUZZ
    @given(base=st.sampled_from(BASES), drawn=scenario_overrides(edgy), seed=st.integers(0, 999))
    def examples(base, drawn, seed):
        counts[check(base, drawn, seed)] += 1

    examples()
    return counts


def test_any_values_load_cleanly_or_run_to_the_end(no_new_fields):
    """Edge values of every kind (0, NaN, inf, 1e300, strings, booleans, None) among
    plausible ones; both outcomes are exercised: at least a tenth of the examples run to the
    end (measured: 14 of 60) and at least half are refused (46 of 60)."""
    counts = fuzz(edgy=True)
    n = counts.total()
    assert n >= 50 and set(counts) <= {"ran", "refused"}, counts
    assert counts["ran"] >= 0.1 * n and counts["refused"] >= 0.5 * n, counts


def test_plausible_values_load_cleanly_or_run_to_the_end(no_new_fields):
    """Only plausible values: many missions load (at least 30% of the examples; measured 24 of
    60), and every one that does runs to its end (the cross-field rules: the course in the area,
    the depth band, the TMA prior...)."""
    counts = fuzz(edgy=False)
    n = counts.total()
    assert n >= 50 and set(counts) <= {"ran", "refused"}, counts
    assert counts["ran"] >= 0.3 * n, counts
