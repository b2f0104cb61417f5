"""Issue 13: configs that passed validation and then failed in reset/step are refused at load.

Everything here calls :func:`load_scenario` only (no World, so no TL field is computed); a
guard fixture makes any PyRAM run an error.
"""

import copy
import re
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bot_env.acoustics import pyram_solver
from bot_env.scenario import (
    MAX_FIELD_MEMORY_BYTES,
    MAX_FIELD_SECONDS,
    SlowFieldWarning,
    field_cost,
    load_scenario,
    read_scenario_dict,
    shipped_scenarios,
)
from bot_env.validation import ConfigError

SHIPPED = ("scenario1", "scenario2", "scenario3", "scenario4")


@pytest.fixture(autouse=True)
def _no_pyram(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a TL field was computed by a validation test")

    monkeypatch.setattr(pyram_solver, "_run", refuse)


def target(name="scenario1", **changes):
    """The first target of a shipped scenario with ``changes`` (``targets`` is replaced whole)."""
    t = copy.deepcopy(read_scenario_dict(name)["targets"][0])
    t.update(changes)
    return [t]


def refused(name, overrides, *fields):
    """Loading fails with a one-line ConfigError that names every one of ``fields``."""
    with pytest.raises(ConfigError) as info:
        load_scenario(name, overrides)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for f in fields:
        assert f in msg, f"{f!r} not in {msg!r}"
    return msg


# ---- what is accepted -------------------------------------------------------------------------


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_load_without_warnings(name):
    assert name in shipped_scenarios()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc = load_scenario(name)
    assert sc.solver.pade_terms == 8 and type(sc.solver.pade_terms) is int


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("scenario1", {"horizon_steps": 45}),
        ("scenario1", {"horizon_steps": 60}),
        ("scenario3", {"horizon_steps": 3}),
        ("scenario3", {"time_step": 60, "horizon_steps": 23}),
        ("scenario4", {"horizon_steps": 10}),
    ],
)
def test_documented_overrides_are_accepted(name, overrides):
    sc = load_scenario(name, overrides)
    assert sc.horizon_steps == overrides["horizon_steps"]


# ---- 1. the nominal course must stay inside the area ------------------------------------------


def test_scenario3_with_hour_steps_is_refused_at_load():
    """Was: an all-False mask after reset and RuntimeError('no feasible action') at step 1."""
    msg = refused("scenario3", {"time_step": 3600.0}, "carrier", "time_step", "horizon_steps")
    assert "prefix" in msg and "area.x[1] = 60000" in msg


def test_scenario1_with_2000_steps_is_refused_at_load():
    """Was: NoFeasibleMove at step 200 (x = 60.3 km, past the area's 60 km)."""
    msg = refused("scenario1", {"horizon_steps": 2000}, "carrier", "horizon_steps", "carrier.speed")
    assert re.search(r"controlled step 200 of horizon_steps 2000, t = 12060 s", msg), msg


def test_a_manoeuvre_that_turns_out_of_the_area_is_refused():
    """East, then a turn to the north at step 5: out through the north edge at 2 km."""
    turn = {"manoeuvres": [{"start_step": 5, "duration_steps": 1, "turn_rate_deg_per_step": -90}]}
    overrides = {"carrier": turn, "area": {"y": [-40000.0, 2000.0]}}
    msg = refused("scenario1", overrides, "carrier.manoeuvres", "area", "1 scripted turn(s)")
    assert "y = " in msg and "area.y[1] = 2000" in msg
    load_scenario("scenario1", {"area": {"y": [-40000.0, 2000.0]}})  # without the turn: inside


def test_the_course_check_is_the_envs_own_track():
    """The last position of a course ending exactly on the edge is accepted (same floats)."""
    sc = load_scenario("scenario1")
    end = sc.carrier.position[0] + sc.total_steps * sc.carrier.course.speed * sc.time_step
    assert load_scenario("scenario1", {"area": {"x": [-20000.0, end]}}).x_range[1] == end
    refused("scenario1", {"area": {"x": [-20000.0, end - 1.0]}}, "carrier", "area")


# ---- 2. standard deviations, positions and speeds bounded -------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"initial_std": [1e200, 0.0, 0.0, 0.0]}, "targets[0].initial_std[0]"),
        ({"initial_std": [0.0, 1e200, 0.0, 0.0]}, "targets[0].initial_std[1]"),
        ({"initial_std": [0.0, 0.0, 0.0, -1.0]}, "targets[0].initial_std[3]"),
        ({"initial_mean": [1e300, -5.0, 0.0, 0.0]}, "targets[0].initial_mean[0]"),
        ({"initial_mean": [25000.0, -1e9, 0.0, 0.0]}, "targets[0].initial_mean[1]"),
    ],
)
def test_huge_target_laws_are_refused(changes, field):
    """Was: initial_std 1e200 squared to inf and a FieldLookupError inside step()."""
    refused("scenario1", {"targets": target(**changes)}, field)


def test_huge_initial_cov_is_refused():
    t = target()
    t[0].pop("initial_std")
    t[0]["initial_cov"] = [[1e300, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    refused("scenario1", {"targets": t}, "targets[0].initial_cov[0][0]")


def test_huge_area_is_refused():
    refused("scenario1", {"area": {"x": [-1e300, 1e300]}}, "area.x[0]")


# ---- 3. the reward scale keeps rewards finite -------------------------------------------------


@pytest.mark.parametrize("scale", [1e307, 1e4, 0.0, float("inf"), "0.01", True])
def test_reward_scale_bounded(scale):
    """Was: reward_scale 1e307 gave -inf rewards."""
    refused("scenario1", {"reward_scale": scale}, "reward_scale")


# ---- 4. integer fields: integral floats become ints, others are refused -----------------------


def test_pade_terms_integral_float_is_the_int():
    """Was: pade_terms 8.0 passed as a float to PyRAM (and another cache key than 8)."""
    sc = load_scenario("scenario1", {"fields": {"solver": {"pade_terms": 8.0}}})
    assert sc.solver.pade_terms == 8 and type(sc.solver.pade_terms) is int
    assert sc.solver.to_dict() == load_scenario("scenario1").solver.to_dict()


@pytest.mark.parametrize("value", [8.5, "8", True, 0, 13])
def test_pade_terms_refused(value):
    refused("scenario1", {"fields": {"solver": {"pade_terms": value}}}, "fields.solver.pade_terms")


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"horizon_steps": 2.5}, "horizon_steps"),
        ({"horizon_steps": True}, "horizon_steps"),
        ({"prefix_steps": "3"}, "prefix_steps"),
        ({"fields": {"solver": {"stability_terms": 1.5}}}, "fields.solver.stability_terms"),
        ({"fields": {"solver": {"cell_average": 1}}}, "fields.solver.cell_average"),
    ],
)
def test_other_integer_and_flag_fields(overrides, field):
    refused("scenario1", overrides, field)


# ---- 5. numeric lists reject strings and booleans ---------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"carrier": {"position": ["0.0", 0.0, 300.0]}}, "carrier.position[0]"),
        ({"carrier": {"position": [True, 0.0, 300.0]}}, "carrier.position[0]"),
        ({"area": {"x": ["-20000", 60000.0]}}, "area.x[0]"),
        ({"area": {"y": [-40000.0, True]}}, "area.y[1]"),
        ({"targets": target(initial_mean=[25000.0, "-5", 0.0, 0.0])}, "initial_mean[1]"),
        ({"targets": target(initial_std=[0.0, 0.0, False, 0.0])}, "initial_std[2]"),
        ({"carrier": {"lattice": {"step": [0.0, 0.0, "25"], "half_width": [0, 0, 2]}}}, "step[2]"),
        ({"carrier": {"lattice": {"step": [0, 0, 25], "half_width": [0, 0, True]}}}, "width[2]"),
    ],
)
def test_numeric_lists_reject_strings_and_booleans(overrides, field):
    """Was: "0.0" read as 0.0 and True as 1.0."""
    refused("scenario1", overrides, field)


# ---- 6. tma a mapping, ocean a known name, alpha away from 0, no prior overflow ---------------


@pytest.mark.parametrize("value", [[1, 2], "filterpy", 5])
def test_tma_must_be_a_mapping(value):
    refused("scenario3", {"tma": value}, "tma", "a mapping")


@pytest.mark.parametrize("value", ["", "  ", "atlantic", "configs", 5, None, "missing.yaml"])
def test_ocean_must_be_a_known_name(value):
    """Was: ocean '' read the current folder (IsADirectoryError)."""
    refused("scenario1", {"ocean": value}, "ocean")


@pytest.mark.parametrize(
    ("tma", "fields"),
    [
        ({"alpha": 1e-200}, ["tma.alpha"]),
        ({"alpha": 1e-3, "kappa": -4.9999999}, ["tma.alpha, tma.kappa"]),
        ({"beta": 1e300}, ["tma.beta"]),
        ({"prior_range_m": 1e300, "prior_range_std_m": 1e300}, ["tma.prior_range_m"]),
        ({"prior_range_m": 1e4, "prior_range_std_m": 1e300}, ["tma.prior_range_std_m"]),
        ({"prior_speed_std_mps": 1e200}, ["tma.prior_speed_std_mps"]),
        ({"sound_speed": 1e-300}, ["tma.sound_speed"]),
        ({"reinit_inflation": 1e300}, ["tma.reinit_inflation"]),
        ({"frequency_std_hz": 1e300}, ["tma.frequency_std_hz"]),
    ],
)
def test_tma_settings_that_overflow_are_refused(tma, fields):
    """Was: alpha 1e-200 a ZeroDivisionError in filterpy, a 1e300 prior an OverflowError."""
    refused("scenario3", {"tma": tma}, *fields)


def test_textbook_alpha_is_accepted():
    assert load_scenario("scenario3", {"tma": {"alpha": 1e-3}}).tma.alpha == 1e-3


# ---- 7. acoustics: frequency range, grid memory and PyRAM time --------------------------------


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"targets": target(tonal_frequency=1e-3)}, "targets[0].tonal_frequency"),
        ({"targets": target(tonal_frequency=25_000.0)}, "targets[0].tonal_frequency"),
        ({"carrier": {"radiated_frequency": 5.0}}, "carrier.radiated_frequency"),
        ({"fields": {"solver": {"dz_wavelengths": 0.0}}}, "fields.solver.dz_wavelengths"),
        ({"fields": {"solver": {"dr_wavelengths": 100.0}}}, "fields.solver.dr_wavelengths"),
        ({"fields": {"solver": {"absorbing_layer_wavelengths": 1e6}}}, "absorbing_layer"),
    ],
)
def test_acoustic_values_out_of_range(overrides, field):
    refused("scenario1", overrides, field)


@pytest.mark.parametrize(
    "overrides",
    [
        {"fields": {"solver": {"dz_wavelengths": 1e-6}}},
        {"fields": {"grid": {"range_step": 1e-3}}},
        {"fields": {"grid": {"depth_step": 1e-4}}},
    ],
)
def test_fields_that_need_gibs_are_refused(overrides):
    """Was: a tiny dz_wavelengths (or grid step) asked PyRAM for hundreds of GiB."""
    msg = refused("scenario1", overrides, "fields", "GiB", "fields.solver.dz_wavelengths")
    assert f"at most {MAX_FIELD_MEMORY_BYTES / 2**30:g} GiB" in msg


def test_fields_that_take_days_are_refused():
    overrides = {"fields": {"solver": {"dr_wavelengths": 1e-6}}}
    msg = refused("scenario1", overrides, "fields.solver.dr_wavelengths")
    assert "would take about" in msg


def test_high_frequencies_warn_with_the_expected_time():
    """Was: 20 kHz accepted with no word about cost; now the estimate is printed."""
    with pytest.warns(SlowFieldWarning, match=r"1000 Hz .* an estimated \d+ (s|min) per field"):
        load_scenario("scenario1", {"targets": target(tonal_frequency=1000.0)})
    with pytest.warns(SlowFieldWarning, match=r"20000 Hz .* an estimated [\d.]+ h per field"):
        load_scenario("scenario1", {"targets": target(tonal_frequency=20_000.0)})


def test_field_cost_follows_the_solver_steps():
    """The estimate grows as the grid PyRAM is given: 1/f^2 cells, times Pade terms."""
    sc = load_scenario("scenario1")
    low = field_cost(sc.ocean, 300.0, sc.grid, sc.solver)
    high = field_cost(sc.ocean, 3000.0, sc.grid, sc.solver)
    assert (low.range_step, low.depth_step) == pyram_solver.solver_steps(300.0, sc.grid, sc.solver)
    assert 80 < high.seconds / low.seconds < 120  # 10x range steps x ~10x depth cells
    assert low.memory_bytes < 64 * 2**20 < high.memory_bytes < MAX_FIELD_MEMORY_BYTES


def test_grid_must_cover_the_carriers_depths():
    msg = refused("scenario1", {"fields": {"grid": {"max_depth": 400.0}}}, "fields.grid.max_depth")
    assert "600" in msg


# ---- 8. the acoustics fields, fuzzed: errors only, never a field --------------------------------

_ACOUSTIC_EDGES = st.sampled_from([0, -1, 1e-300, 1e300, float("nan"), "8", True, None, 2.5])


def _maybe(inside):
    return st.one_of(inside, inside, inside, _ACOUSTIC_EDGES)


_acoustics = st.fixed_dictionaries(
    {},
    optional={
        "tonal_frequency": _maybe(st.floats(1e-3, 3e4)),
        "radiated_frequency": _maybe(st.floats(1e-3, 3e4)),
        "solver": st.fixed_dictionaries(
            {},
            optional={
                "dr_wavelengths": _maybe(st.floats(1e-7, 100)),
                "dz_wavelengths": _maybe(st.floats(1e-7, 2)),
                "pade_terms": _maybe(st.integers(0, 14)),
                "stability_terms": _maybe(st.integers(-1, 3)),
                "absorbing_layer_wavelengths": _maybe(st.floats(1e-3, 1e4)),
                "near_field_cone_deg": _maybe(st.floats(0, 100)),
                "cell_average": _maybe(st.booleans()),
            },
        ),
        "grid": st.fixed_dictionaries(
            {},
            optional={
                "max_range": _maybe(st.floats(1, 6e5)),
                "range_step": _maybe(st.floats(1e-4, 1e4)),
                "max_depth": _maybe(st.floats(1, 12_000)),
                "depth_step": _maybe(st.floats(1e-4, 1e3)),
            },
        ),
    },
)


@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(drawn=_acoustics)
def test_acoustic_settings_are_refused_by_name_or_affordable(drawn):
    """Either a one-line ConfigError naming an acoustics field, or fields whose estimated
    PyRAM memory and time are within the limits (nothing is computed: see ``_no_pyram``)."""
    overrides: dict = {}
    if "tonal_frequency" in drawn:
        overrides["targets"] = target(tonal_frequency=drawn["tonal_frequency"])
    if "radiated_frequency" in drawn:
        overrides["carrier"] = {"radiated_frequency": drawn["radiated_frequency"]}
    fields = {k: drawn[k] for k in ("solver", "grid") if k in drawn}
    if fields:
        overrides["fields"] = fields
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SlowFieldWarning)
            sc = load_scenario("scenario1", overrides)
    except ConfigError as err:
        msg = str(err)
        assert "\n" not in msg
        assert re.match(r"^(targets\[0\]\.tonal_frequency|carrier|fields)[\w.\[\]]*: ", msg)
        return
    for f in {sc.carrier.radiated_frequency, sc.targets[0].tonal_frequency}:
        cost = field_cost(sc.ocean, f, sc.grid, sc.solver)
        assert cost.memory_bytes <= MAX_FIELD_MEMORY_BYTES
        assert cost.seconds <= MAX_FIELD_SECONDS
    assert type(sc.solver.pade_terms) is int and type(sc.solver.stability_terms) is int
