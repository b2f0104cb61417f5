"""Physics of the moving parts, each against an independent calculation written here."""

import math

import numpy as np
import pytest

from bot_env.costs import CostConfig, HideFactor
from bot_env.models.carrier import ActionLattice, Manoeuvre, NominalCourse, OperatingLimits
from bot_env.models.measurement import measurement_function, wrap_angle
from bot_env.models.targets import NCVTargetModel
from bot_env.validation import ConfigError


@pytest.mark.parametrize(
    "dx, dy, expected_deg",
    [(0, 1, 0), (1, 1, 45), (1, 0, 90), (1, -1, 135), (0, -1, -180), (-1, -1, -135), (-1, 0, -90)],
)
def test_bearing_is_clockwise_from_north_and_wrapped(dx, dy, expected_deg):
    target = np.array([100.0 + 1000 * dx, 0.0, 200.0 + 1000 * dy, 0.0, 300.0])
    b = float(measurement_function(target, np.array([100.0, 200.0]), np.zeros(2))[0])
    assert math.degrees(b) == pytest.approx(expected_deg)
    assert -math.pi <= b < math.pi


def test_wrap_angle_range():
    a = np.linspace(-20, 20, 1001)
    w = wrap_angle(a)
    assert np.all((w >= -np.pi) & (w < np.pi))
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)


def test_doppler_closing_raises_the_frequency():
    # carrier at origin, target 10 km north coming south at 5 m/s: closing at 5 m/s
    still = np.zeros(2)
    f = measurement_function(np.array([0.0, 0.0, 10_000.0, -5.0, 300.0]), still, still)[1]
    assert f == pytest.approx(300.0 * (1 + 5.0 / 1500.0))
    opening = measurement_function(np.array([0.0, 0.0, 10_000.0, 5.0, 300.0]), still, still)[1]
    assert opening < 300.0
    # crossing at right angles: no radial velocity, no shift
    crossing = measurement_function(np.array([0.0, 7.0, 10_000.0, 0.0, 300.0]), still, still)[1]
    assert crossing == pytest.approx(300.0)


def test_ncv_moments_match_the_closed_form():
    dt, sigma, n = 60.0, 0.004, 7
    model = NCVTargetModel(dt, sigma)
    mean, cov = model.moments(np.array([1000.0, 2.0, -500.0, 1.0]), np.zeros((4, 4)), n)
    # x_n = x0 + n T v0 + sum_i ((n - 1 - i) T^2 + T^2 / 2) eps_i ; v_n = v0 + T sum_i eps_i
    var_x = sigma**2 * dt**4 * sum((n - i - 0.5) ** 2 for i in range(n))
    var_v = sigma**2 * dt**2 * n
    cov_xv = sigma**2 * dt**3 * sum(n - i - 0.5 for i in range(n))
    np.testing.assert_allclose(mean, [1000 + n * dt * 2, 2.0, -500 + n * dt, 1.0])
    assert cov[0, 0] == pytest.approx(var_x)
    assert cov[1, 1] == pytest.approx(var_v)
    assert cov[0, 1] == pytest.approx(cov_xv)
    assert cov[0, 2] == pytest.approx(0.0)


def test_ncv_simulation_has_the_model_moments():
    model = NCVTargetModel(60.0, 0.004)
    rng = np.random.default_rng(0)
    runs, n = 20_000, 5
    w0 = np.array([0.0, 1.0, 0.0, -1.0])
    traj = model.simulate(np.tile(w0, (runs, 1)), rng.standard_normal((n, runs, 2)))
    mean, cov = model.moments(w0, np.zeros((4, 4)), n)
    standard_error = np.sqrt(np.diag(cov) / runs)
    assert np.all(np.abs(traj[-1].mean(axis=0) - mean) < 4 * standard_error)
    scale = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    assert np.all(np.abs(np.cov(traj[-1].T) - cov) < 0.05 * scale)  # ~0.7% sampling error


def test_lattice_index_offset_roundtrip():
    lat = ActionLattice(step=(100.0, 100.0, 25.0), half_width=(1, 1, 2))
    assert lat.n_actions == 45
    np.testing.assert_array_equal(lat.index_to_offset(lat.zero_action), [0, 0, 0])
    for k in range(lat.n_actions):
        assert lat.offset_to_index(lat.index_to_offset(k)) == k
    assert {tuple(o) for o in lat.offsets} == {
        (i * 100.0, j * 100.0, m * 25.0)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for m in (-2, -1, 0, 1, 2)
    }
    with pytest.raises(ValueError, match="action"):
        lat.index_to_offset(45)
    with pytest.raises(ValueError, match="lattice move"):
        lat.offset_to_index([50.0, 0.0, 0.0])


def test_lattice_validation():
    with pytest.raises(ConfigError, match="half_width"):
        ActionLattice.from_dict({"step": [0, 0, 25], "half_width": [0, 0, -1]})
    with pytest.raises(ConfigError, match="step 0"):
        ActionLattice.from_dict({"step": [0, 0, 0], "half_width": [0, 0, 2]})


def test_feasibility_at_the_surface_and_the_floor():
    limits = OperatingLimits(
        min_depth=20.0, max_depth=600.0, x_range=(-1e4, 1e4), y_range=(-1e4, 1e4)
    )
    lat = ActionLattice(step=(0.0, 0.0, 25.0), half_width=(0, 0, 2))
    near_surface = limits.feasible(np.array([0.0, 0.0, 40.0]) + lat.offsets)
    np.testing.assert_array_equal(near_surface, [False, False, True, True, True])  # 40-50, 40-25
    near_floor = limits.feasible(np.array([0.0, 0.0, 580.0]) + lat.offsets)
    np.testing.assert_array_equal(near_floor, [True, True, True, False, False])
    assert not limits.feasible(np.array([2e4, 0.0, 100.0]))


def test_course_with_turns():
    course = NominalCourse(5.0, 90.0, (Manoeuvre(2, 2, 30.0), Manoeuvre(6, 2, -30.0)))
    h = course.headings(10)
    np.testing.assert_allclose(h, [90, 90, 90, 120, 150, 150, 150, 120, 90, 90, 90])
    d = course.displacements(10, 60.0)
    # straight legs: 300 m east
    np.testing.assert_allclose(d[0], [300.0, 0.0, 0.0], atol=1e-9)
    # a turning step follows the chord of its arc: length 2 R sin(theta / 2), R = L / theta
    theta = math.radians(30.0)
    chord = 2 * (300.0 / theta) * math.sin(theta / 2)
    assert np.linalg.norm(d[2]) == pytest.approx(chord)
    assert math.degrees(math.atan2(d[2, 0], d[2, 1])) == pytest.approx(105.0)


def test_hide_factor_continuity_and_range():
    f = HideFactor(epsilon=0.1, low_db=80.0, high_db=200.0)
    x = np.linspace(0, 300, 3001)
    y = f(x)
    assert float(f(80.0)) == pytest.approx(1.0)
    assert float(f(200.0)) == pytest.approx(0.1)
    assert float(f(140.0)) == pytest.approx(0.55)
    assert np.all(y[x < 80] == 1.0) and np.all(y[x >= 200] == pytest.approx(0.1))
    assert np.all(np.diff(y) <= 1e-12)
    assert np.max(np.abs(np.diff(y))) < 0.01  # continuous: no jump on a 0.1 dB grid


def test_cost_config():
    c = CostConfig.from_dict({"kind": "detection", "weights": [0.25, 0.75]}, 2)
    assert float(c.stage_cost(np.array([80.0, 100.0]), np.zeros(2))) == pytest.approx(95.0)
    h = CostConfig.from_dict({"kind": "detect_and_hide", "epsilon": 0.1}, 1)
    assert float(h.stage_cost(np.array([[90.0]]), np.array([[140.0]]))[0]) == pytest.approx(49.5)
    with pytest.raises(ConfigError, match="sum to 1"):
        CostConfig.from_dict({"kind": "detection", "weights": [0.5, 0.6]}, 2)
    with pytest.raises(ConfigError, match="weights"):
        CostConfig.from_dict({"kind": "detection", "weights": [1.0]}, 2)
    with pytest.raises(ConfigError, match="detect_and_hide"):
        CostConfig.from_dict({"kind": "detection", "epsilon": 0.2}, 1)
