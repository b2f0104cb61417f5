"""The simulator (bot_env/sim/core.py, branches.py) against its rules written out, fast.

Coarse acoustics and 3 controlled steps (the missions are built once per process, so a
mutant's forked test run reuses them): the sonar equation both ways, the cost, the TMA fed
the sonar's measurements (a filter bank of one episode driven by hand), the reset's prefix
on the nominal course, the decisions' bookkeeping, the planner's branches and the holding
fallback. mutmut runs these for the simulation core (docs/validation.md, "Mutation testing");
``test_core.py`` checks the full-size scenarios.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from gymnasium.utils import seeding
from scipy.special import ndtr

import bot_env  # noqa: F401
from bot_env.acoustics.field import FieldLookupError
from bot_env.envs.bot_env import load_mission
from bot_env.sim import BranchState, Simulator, prefix_positions
from bot_env.sim.core import make_filter_bank, make_sensor
from bot_env.sim.features import PlannerFeatures
from bot_env.sim.observation import observation_space
from bot_env.sim.state import Belief, EpisodeDraws, TargetLaws
from bot_env.tma import FilterBank, TargetLaw
from bot_env.validation import ConfigError

COARSE = {
    "fields": {
        "grid": {"range_step": 1000.0, "depth_step": 50.0},
        "solver": {"dr_wavelengths": 30.0, "dz_wavelengths": 0.25},
    },
    "horizon_steps": 3,
}
VARIANTS = {
    "": {},
    #: a stochastic detector (Pd = Phi(SE / 30 dB)): the detections follow the draws
    "noisy": {"sonar": {"se_sigma_db": 30.0}},
    "deaf": {"sonar": {"require_detection": False}},
    "truth": {"state_source": "true"},
    "unpacked": {},
    #: scenario 2 turning in its first and last steps: d_0, d_1 and d_2 all differ
    "turning": {
        "carrier": {
            "manoeuvres": [
                {"start_step": 0, "duration_steps": 1, "turn_rate_deg_per_step": 30.0},
                {"start_step": 2, "duration_steps": 1, "turn_rate_deg_per_step": -60.0},
            ]
        }
    },
    #: scenario 3 with a second target: two tracks per episode
    "two": {
        "targets": [
            {
                "name": "T1",
                "depth": 300.0,
                "initial_mean": [15000.0, -4.0, 6000.0, -1.0],
                "initial_std": [1000.0, 1.0, 1000.0, 1.0],
                "sigma_eps": 0.001,
                "tonal_frequency": 300.0,
                "source_level": 145.0,
            },
            {
                "name": "T2",
                "depth": 100.0,
                "initial_mean": [9000.0, -2.0, -7000.0, 3.0],
                "initial_std": [800.0, 1.0, 800.0, 1.0],
                "sigma_eps": 0.002,
                "tonal_frequency": 280.0,
                "source_level": 140.0,
            },
        ]
    },
}


@functools.cache
def _mission(name: str, variant: str = ""):
    """A coarse mission, built once per process (a forked mutant's tests reuse it);
    ``"unpacked"``: its world does not pack its fields (the generic path)."""
    mission = load_mission(name, {**COARSE, **VARIANTS[variant]})
    if variant == "unpacked":
        mission.world._packed = None  # what packed_fields caches when the fields do not pack
    return mission


def _rngs(seeds):
    return [seeding.np_random(s)[0] for s in seeds]


def _signal_excess(sonar, source_level, loss):
    """SE = SL - TL - (NL - DI) - DT (dB), written out."""
    return (
        source_level
        - loss
        - (sonar.noise_level - sonar.directivity_index)
        - sonar.detection_threshold
    )


def _losses(mission, carrier, targets):
    """C^W and C^S (n, K) from each target's fields at the horizontal range and the carrier's
    depth (TLField.tl), for carriers (n, 3) and target states (n, K, 4)."""
    world = mission.world
    r = np.hypot(targets[..., 0] - carrier[:, None, 0], targets[..., 2] - carrier[:, None, 1])
    z = np.broadcast_to(carrier[:, None, 2], r.shape)
    cw = np.stack([f.tl(r[:, k], z[:, k]) for k, f in enumerate(world.cw_fields)], axis=1)
    cs = np.stack([f.tl(r[:, k], z[:, k]) for k, f in enumerate(world.cs_fields)], axis=1)
    return cw, cs


def check_outcome(sim, out):
    """An outcome against the sonar equation both ways, the detector and the cost."""
    mission, sc, s = sim.mission, sim.scenario, sim.state
    rows = out.rows
    t = s.t[rows]
    targets = s.targets[rows, t]
    cw, cs = _losses(mission, s.carrier[rows], targets)
    np.testing.assert_allclose(out.cw, cw, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(out.cs, cs, rtol=1e-12, atol=1e-9)
    sl = np.array([tgt.source_level for tgt in sc.targets])
    se = _signal_excess(sc.sonar.equation, sl, cw)
    np.testing.assert_allclose(out.signal_excess, se, rtol=0, atol=1e-9)
    sigma = sc.sonar.equation.se_sigma_db
    if sigma == 0.0:
        np.testing.assert_array_equal(out.detected, se > 0.0)
    else:
        np.testing.assert_array_equal(out.detected, s.detect_draws[rows, t] < ndtr(se / sigma))
    np.testing.assert_array_equal(s.detected[rows], out.detected)
    cse = _signal_excess(sc.target_sonar, sc.carrier.source_level, cs)
    np.testing.assert_allclose(out.counter_signal_excess, cse, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(out.counter_detected, cse > 0.0)
    weights = np.asarray(sc.cost.weights, dtype=float)
    if sc.cost.kind == "detection":
        assert out.hide_factor is None
        np.testing.assert_allclose(out.cost, (weights * cw).sum(axis=1), rtol=1e-12)
    else:
        h = sc.cost.hide
        f = np.interp(cs, [h.low_db, h.high_db], [1.0, h.epsilon])
        np.testing.assert_allclose(out.hide_factor, f, rtol=1e-12)
        np.testing.assert_allclose(out.cost, (weights * cw * f).sum(axis=1), rtol=1e-12)
    n, k = rows.size, sim.n_targets
    assert out.cost.shape == (n,) and out.cw.shape == out.cs.shape == (n, k)
    assert out.tma_repaired.shape == (n,) and out.tma_repaired.dtype == bool
    assert out.tma_reinitialized.shape == (n, k) and out.tma_reinitialized.dtype == bool


def check_masks(sim, rows):
    """The next decision's mask: the moves inside the limits at the end of the step, the
    holding fallback when there is none, all moves once the episode ended."""
    mission, s = sim.mission, sim.state
    for i in np.asarray(rows).tolist():
        if s.controlled[i] >= sim.scenario.horizon_steps:
            assert s.mask[i].all() and not s.no_feasible_move[i]
            continue
        t = int(s.t[i])
        ends = s.carrier[i] + mission.nominal_displacement(t) + mission.lattice.offsets
        feasible = mission.limits.feasible(ends)
        assert s.no_feasible_move[i] == (not feasible.any())
        want = feasible if feasible.any() else mission.holding_moves(s.carrier[i], t)
        np.testing.assert_array_equal(s.mask[i], want)


# ------------------------------------------------------------------------ construction


def test_the_sensor_and_filter_bank_are_the_scenarios():
    mission = _mission("scenario3")
    sc = mission.scenario
    sensor = make_sensor(mission)
    assert sensor.equation is sc.sonar.equation
    sl = np.array([t.source_level for t in sc.targets])
    np.testing.assert_allclose(
        sensor.signal_excess(np.zeros(sc.n_targets)), _signal_excess(sc.sonar.equation, sl, 0.0)
    )
    np.testing.assert_array_equal(sensor.tonal_frequencies, [t.tonal_frequency for t in sc.targets])
    assert sensor.bearing_std == math.radians(sc.sonar.bearing_std_deg)
    assert sensor.frequency_std == sc.sonar.frequency_std_hz
    assert sensor.require_detection is True
    assert make_sensor(_mission("scenario2", "deaf")).require_detection is False
    assert make_filter_bank(_mission("scenario2"), 3) is None
    bank = make_filter_bank(mission, 3)
    assert isinstance(bank, FilterBank)
    assert bank.config is sc.tma and bank.dt == sc.time_step
    assert bank.n_envs == 3 and bank.n_targets == sc.n_targets
    assert bank.sigma_eps == [t.model.sigma_eps for t in sc.targets]
    for law, tgt in zip(bank.laws, sc.targets, strict=True):
        want = TargetLaw.from_target(tgt)
        np.testing.assert_array_equal(law.mean, want.mean)
        np.testing.assert_array_equal(law.cov, want.cov)
        assert law.model is tgt.model and law.name == want.name


@pytest.mark.parametrize("name", ["scenario2", "scenario5"])
def test_a_simulator_is_its_scenarios(name):
    mission = _mission(name)
    sc, lat = mission.scenario, mission.lattice
    sim = Simulator(mission, 3)
    k, a_n = sc.n_targets, lat.n_actions
    assert sim.n == 3 and sim.n_targets == k and sim.mission is mission
    assert sim.observation_features is None and sim.features is None
    assert sim.observation_space == observation_space(k, None, a_n)
    assert sim.state.targets.shape == (3, sc.total_steps + 1, k, 4)
    assert sim.state.mask.shape == (3, a_n) and sim.state.mask.all()
    assert sim.true_state == (sc.state_source == "true")
    assert (sim.tma is None) == (sc.tma is None)
    cse0 = _signal_excess(sc.target_sonar, sc.carrier.source_level, 0.0)
    assert sim.counter_offset == pytest.approx(cse0, abs=1e-12)
    laws = TargetLaws.from_targets(sc.targets)
    np.testing.assert_array_equal(sim.laws.mean, laws.mean)
    planner = Simulator(mission, 2, "planner")
    assert planner.observation_features == "planner"
    assert isinstance(planner.features, PlannerFeatures)
    assert planner.observation_space == observation_space(k, "planner", a_n)
    with pytest.raises(ConfigError, match=r"^observation_features: got 'plan'"):
        Simulator(mission, 2, "plan")


# ------------------------------------------------------------------------ reset, step


def test_reset_draws_the_episode_and_runs_the_prefix_on_the_nominal_course():
    mission = _mission("scenario3")
    sc = mission.scenario
    sim = Simulator(mission, 3)
    rows = np.array([2, 0])
    seen = []
    last = sim.reset(rows, _rngs([5, 6]), seen.append)
    s = sim.state
    assert len(seen) == sc.prefix_steps + 1 and seen[-1] is last
    for out in seen:
        np.testing.assert_array_equal(out.rows, rows)
        assert out.requested is None and out.applied is None and not out.replaced.any()
    draws = EpisodeDraws.draw(_rngs([5, 6]), sc.total_steps, sc.n_targets)
    np.testing.assert_array_equal(
        s.targets[rows], draws.target_paths(TargetLaws.from_targets(sc.targets))
    )
    np.testing.assert_array_equal(s.meas_noise[rows], draws.meas_noise)
    np.testing.assert_array_equal(s.detect_draws[rows], draws.detect_draws)
    path = prefix_positions(mission, sc.prefix_steps)
    np.testing.assert_allclose(
        path,
        sc.carrier.position
        + np.vstack([np.zeros(3), np.cumsum(mission.nominal[: sc.prefix_steps], 0)]),
        rtol=1e-12,
        atol=1e-9,
    )
    for i in rows:
        np.testing.assert_array_equal(s.carrier[i], path[-1])  # the simulator's float steps
        np.testing.assert_array_equal(s.carrier_prev[i], path[-2])
        assert s.t[i] == sc.prefix_steps and s.controlled[i] == 0
    assert not s.carrier[1].any() and s.t[1] == 0  # an episode not reset is untouched
    check_masks(sim, rows)
    # a used episode reset again is the new episode, whatever it went through
    for _ in range(2):
        sim.step(rows, np.array([np.flatnonzero(m)[0] for m in s.mask[rows]]))
    sim.reset(rows[:1], _rngs([9]))
    fresh = Simulator(mission, 1)
    fresh.reset(np.array([0]), _rngs([9]))
    for name in ("t", "controlled", "carrier", "carrier_prev", "targets", "mask", "detected"):
        np.testing.assert_array_equal(
            getattr(s, name)[2], getattr(fresh.state, name)[0], err_msg=name
        )
    np.testing.assert_array_equal(sim.tma.initialized[2], fresh.tma.initialized[0])
    assert fresh.tma.initialized[0].all()
    np.testing.assert_array_equal(sim.tma.mean[2], fresh.tma.mean[0])
    np.testing.assert_array_equal(sim.tma.cov[2], fresh.tma.cov[0])


@pytest.mark.parametrize("name", ["scenario2", "scenario5"])
def test_steps_move_the_carrier_and_report_the_outcome(name):
    """p_{t+1} = p_t + d_t + a with an infeasible request replaced by the nearest allowed
    move; the counters, the outcome written out and the masks, to the end of the episode."""
    mission = _mission(name)
    sc, lat = mission.scenario, mission.lattice
    sim = Simulator(mission, 3)
    rows = np.array([1, 2, 0])
    outs = [sim.reset(rows, _rngs([1, 2, 3]))]
    s = sim.state
    check_outcome(sim, outs[0])
    rng = np.random.default_rng(0)
    for step in range(sc.horizon_steps):
        p, t = s.carrier[rows].copy(), s.t[rows].copy()
        mask = s.mask[rows].copy()
        requested = rng.integers(0, lat.n_actions, rows.size)
        requested[0] = np.flatnonzero(~mask[0])[0] if not mask[0].all() else requested[0]
        sent = requested.copy()
        out = sim.step(rows, sent)
        sent[:] = -1  # the outcome holds copies
        applied = [lat.nearest_feasible(int(a), m) for a, m in zip(requested, mask, strict=True)]
        np.testing.assert_array_equal(out.requested, requested)
        np.testing.assert_array_equal(out.applied, applied)
        np.testing.assert_array_equal(out.replaced, requested != np.array(applied))
        for j, i in enumerate(rows):
            want = p[j] + mission.nominal[t[j]] + lat.offsets[applied[j]]
            np.testing.assert_array_equal(s.carrier[i], want)
            np.testing.assert_array_equal(s.carrier_prev[i], p[j])
            assert s.t[i] == t[j] + 1 and s.controlled[i] == step + 1
        check_outcome(sim, out)
        check_masks(sim, rows)
        outs.append(out)
    assert (s.controlled == sc.horizon_steps).all() and s.mask.all()


def test_a_stochastic_detector_follows_the_episodes_draws():
    mission = _mission("scenario2", "noisy")
    sim = Simulator(mission, 4)
    rows = np.arange(4)
    outs = [sim.reset(rows, _rngs([10, 11, 12, 13]))]
    check_outcome(sim, outs[0])
    for _ in range(3):
        outs.append(sim.step(rows, np.full(4, mission.lattice.zero_action)))
        check_outcome(sim, outs[-1])
    detected = np.stack([o.detected for o in outs])
    assert detected.any() and not detected.all()  # the draws decide
    deaf = Simulator(_mission("scenario2", "deaf"), 2)
    out = deaf.reset(np.arange(2), _rngs([1, 2]))
    assert out.detected.all()  # no detection required: every target heard


def test_fields_that_do_not_pack_give_the_same_outcomes():
    """Without the packed fields the world's generic path: the same losses and cost."""
    sim = Simulator(_mission("scenario5"), 2)
    rows = np.arange(2)
    packed = sim.reset(rows, _rngs([4, 5]))
    again = Simulator(_mission("scenario5", "unpacked"), 2)
    assert again.world.packed_fields() is None
    generic = again.reset(rows, _rngs([4, 5]))
    for field in ("cw", "cs", "cost", "hide_factor", "signal_excess", "counter_signal_excess"):
        np.testing.assert_allclose(getattr(generic, field), getattr(packed, field), rtol=1e-12)
    np.testing.assert_array_equal(generic.detected, packed.detected)
    check_outcome(again, generic)
    sim = Simulator(_mission("scenario3", "unpacked"), 1)
    out = sim.reset(np.array([0]), _rngs([1]))
    assert out.hide_factor is None
    check_outcome(sim, out)


def test_a_position_that_is_not_finite_is_an_error():
    sim = Simulator(_mission("scenario2"), 1)
    sim.reset(np.array([0]), _rngs([0]))
    sim.state.carrier[0, 0] = np.nan
    with pytest.raises(FieldLookupError, match=r"^Simulator: positions must be finite"):
        sim.step(np.array([0]), np.array([sim.lattice.zero_action]))


# ------------------------------------------------------------------------ the TMA


def _hand_bank(sim):
    sc = sim.scenario
    laws = [TargetLaw.from_target(t) for t in sc.targets]
    return FilterBank(sc.tma, sc.time_step, [t.model.sigma_eps for t in sc.targets], 1, laws)


def _hand_tma_step(sim, bank, i, t, velocity):
    """The TMA rule for episode i at time t, one filter at a time: a target without a track
    starts one at its first detection; a track steps (predict, then update if detected) at
    every time after 0, with the sonar's noisy bearing and frequency."""
    s = sim.state
    c_xy = s.carrier[i, :2][None]
    c_v = np.asarray(velocity, dtype=float)[None]
    bearing, freq = sim.sensor.measure_rows(
        c_xy, c_v, s.targets[i, t][None], s.meas_noise[i, t][None]
    )
    repaired, fired = False, np.zeros(sim.n_targets, dtype=bool)
    for k in range(sim.n_targets):
        det = bool(s.detected[i, k])
        if not bank.initialized[0, k]:
            if det:
                bank.initialize([k], c_xy, bearing[:, k], freq[:, k], np.array([t]), c_v)
        elif t > 0:
            z = np.array([[bearing[0, k], freq[0, k]]])
            car = np.concatenate([c_xy, c_v], axis=1)
            rep, f = bank.step([k], np.array([det]), z, car)
            repaired |= bool(rep[0])
            fired[k] = bool(f[0])
    return repaired, fired


def _velocity(sim, i):
    s = sim.state
    if s.t[i] == 0:
        return sim.mission.nominal[0, :2] / sim.scenario.time_step
    return (s.carrier[i, :2] - s.carrier_prev[i, :2]) / sim.scenario.time_step


def test_the_tma_is_fed_what_the_sonar_measures():
    """Episode by episode, a bank of one driven by hand sees the same tracks at every time
    (the prefix: tracks start at a first detection; then steps with and without detections)."""
    mission = _mission("scenario3")
    sim = Simulator(mission, 2)
    rows = np.array([1, 0])
    hands = {int(i): _hand_bank(sim) for i in rows}

    def each(out):
        for j, i in enumerate(out.rows.tolist()):
            t = int(sim.state.t[i])
            np.testing.assert_allclose(
                sim.carrier_velocity(np.array([i]))[0], _velocity(sim, i), rtol=1e-12
            )
            rep, fired = _hand_tma_step(sim, hands[i], i, t, _velocity(sim, i))
            assert out.tma_repaired[j] == rep
            np.testing.assert_array_equal(out.tma_reinitialized[j], fired)
            check_bank(sim, i, hands[i])

    sim.reset(rows, _rngs([3, 4]), each)
    assert sim.tma.initialized.all()  # the 22-minute prefix started the tracks
    for _ in range(3):
        out = sim.step(rows, np.full(2, mission.lattice.zero_action))
        each(out)


def check_bank(sim, i, hand):
    np.testing.assert_array_equal(sim.tma.initialized[i], hand.initialized[0])
    for k in np.flatnonzero(hand.initialized[0]).tolist():
        np.testing.assert_allclose(sim.tma.mean[i, k], hand.mean[0, k], rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(sim.tma.cov[i, k], hand.cov[0, k], rtol=1e-10, atol=1e-9)


# ------------------------------------------------------------------------ what the agent sees


def test_the_belief_is_the_truth_or_the_tma():
    known = Simulator(_mission("scenario2"), 2)
    rows = np.array([1, 0])
    known.reset(rows, _rngs([3, 4]))
    b = known.belief(rows)
    np.testing.assert_array_equal(b.mean, known.state.present_targets(rows))
    assert b.cov.shape == (2, 2, 4, 4) and not b.cov.any()
    assert b.known.shape == (2, 2) and b.known.all() and b.known.dtype == bool
    assert b.tma_mean is None and b.tma_cov is None and b.tma_initialized is None
    sim = Simulator(_mission("scenario3"), 3)
    sim.reset(rows, _rngs([3, 4]))
    b = sim.belief(np.array([1, 2, 0]))
    for j, i in enumerate([1, 2, 0]):
        if sim.tma.initialized[i, 0]:
            np.testing.assert_array_equal(b.mean[j, 0], sim.tma.mean[i, 0, :4])
            np.testing.assert_array_equal(b.cov[j, 0], sim.tma.cov[i, 0, :4, :4])
            np.testing.assert_array_equal(b.tma_mean[j, 0], sim.tma.mean[i, 0])
            np.testing.assert_array_equal(b.tma_cov[j, 0], sim.tma.cov[i, 0])
        else:  # episode 2 was never reset: no track
            np.testing.assert_array_equal(b.mean[j, 0], np.zeros(4))
            np.testing.assert_array_equal(b.cov[j, 0], np.eye(4))
            assert np.isnan(b.tma_mean[j, 0]).all() and np.isnan(b.tma_cov[j, 0]).all()
        assert b.known[j, 0] == b.tma_initialized[j, 0] == sim.tma.initialized[i, 0]
    assert b.known[0, 0] and not b.known[1, 0]
    truth = Simulator(_mission("scenario3", "truth"), 1)
    truth.reset(np.array([0]), _rngs([3]))
    b = truth.belief(np.array([0]))
    np.testing.assert_array_equal(b.mean, truth.state.present_targets(np.array([0])))
    assert not b.cov.any() and b.known.all()
    np.testing.assert_array_equal(b.tma_mean[0], truth.tma.mean[0])  # the TMA still runs


@pytest.mark.parametrize("features", [None, "planner"])
def test_the_observation_is_the_table_of_the_belief(features):
    mission = _mission("scenario3")
    sc = mission.scenario
    sim = Simulator(mission, 2, features)
    rows = np.array([1, 0])
    sim.reset(rows, _rngs([7, 8]))
    sim.step(rows, np.full(2, mission.lattice.zero_action))
    s = sim.state
    obs, clipped = sim.observation(rows)
    assert obs.dtype == np.float32 and clipped == []
    b = sim.belief(rows)
    d = 4 + 9 * sc.n_targets
    for j, i in enumerate(rows):
        t = int(s.t[i])
        heading = mission.nominal_heading(t)
        v = (s.carrier[i, :2] - s.carrier_prev[i, :2]) / sc.time_step
        m, c = b.mean[j, 0], b.cov[j, 0]
        sx, sy = math.sqrt(max(c[0, 0], 1.0)), math.sqrt(max(c[2, 2], 1.0))
        want = [
            s.carrier[i, 2] / 1000.0,
            math.sin(heading),
            math.cos(heading),
            (sc.horizon_steps - 1) / sc.horizon_steps,
            (m[0] - s.carrier[i, 0]) / 1000.0,
            (m[2] - s.carrier[i, 1]) / 1000.0,
            m[1] - v[0],
            m[3] - v[1],
            sc.targets[0].depth / 1000.0,
            math.log10(sx),
            math.log10(sy),
            c[0, 2] / (sx * sy),
            1.0,
        ]
        np.testing.assert_allclose(obs[j, :d], np.array(want, np.float32), rtol=2e-6, atol=1e-6)
    if features is None:
        assert obs.shape == (2, d)
    else:
        want = sim.features.features(
            s.carrier[rows], s.t[rows], s.mask[rows], b.mean, b.cov, b.known
        )
        np.testing.assert_array_equal(obs[:, d:], want.astype(np.float32))
    # a belief far outside the bounds is clipped, and its columns are named
    far = Belief(b.mean.copy(), b.cov, b.known)
    far.mean[1, 0, 0] += 5e6
    far.mean[0, 0, 3] -= 1e3
    obs, clipped = sim.observation(rows, far)
    assert clipped == [4, 7]
    assert obs[1, 4] == 1000.0 and obs[0, 7] == -200.0


def test_decision_keys_are_copies_of_the_carriers_knowledge():
    mission = _mission("scenario3")
    sim = Simulator(mission, 2)
    rows = np.array([1, 0])
    sim.reset(rows, _rngs([7, 8]))
    sim.step(rows, np.full(2, mission.lattice.zero_action))
    s = sim.state
    keys = sim.decision_keys(rows)
    b = sim.belief(rows)
    want = {
        "action_mask": s.mask[rows],
        "carrier_position": s.carrier[rows],
        "time_index": s.t[rows],
        "steps_remaining": mission.horizon_steps - s.controlled[rows],
        "detected": s.detected[rows],
        "belief_mean": b.mean,
        "belief_cov": b.cov,
        "belief_known": b.known,
        "tma_mean": b.tma_mean,
        "tma_cov": b.tma_cov,
        "tma_initialized": b.tma_initialized,
    }
    assert list(keys) == list(want)
    for name, value in want.items():
        np.testing.assert_array_equal(keys[name], value, err_msg=name)
    np.testing.assert_array_equal(keys["steps_remaining"], [2, 2])
    keys["carrier_position"][:] = 0.0
    keys["action_mask"][:] = False
    assert s.carrier[rows].any() and s.mask[rows].any()
    given = sim.decision_keys(rows, b)
    assert given["belief_mean"] is b.mean
    plain = Simulator(_mission("scenario2"), 1)
    plain.reset(np.array([0]), _rngs([1]))
    assert "tma_mean" not in plain.decision_keys(np.array([0]))


def test_the_carrier_velocity_is_the_last_move_or_the_first_course_step():
    mission = _mission("scenario2")
    sim = Simulator(mission, 2)
    sim.reset(np.arange(2), _rngs([1, 2]))  # no prefix: time 0
    s = sim.state
    np.testing.assert_array_equal(s.carrier, [mission.scenario.carrier.position] * 2)
    np.testing.assert_array_equal(s.carrier_prev, s.carrier)  # no earlier position yet
    dt = mission.scenario.time_step
    np.testing.assert_array_equal(
        sim.carrier_velocity(np.arange(2)), [mission.nominal[0, :2] / dt] * 2
    )
    sim.step(np.arange(2), np.array([0, mission.lattice.n_actions - 1]))
    s = sim.state
    np.testing.assert_array_equal(
        sim.carrier_velocity(np.array([1, 0])),
        (s.carrier[[1, 0], :2] - s.carrier_prev[[1, 0], :2]) / dt,
    )


# ------------------------------------------------------------------------ the planner's branches


def _branch_state(sim, i, carrier_previous):
    view = {key: value[0] for key, value in sim.decision_keys(np.array([i])).items()}
    return BranchState.from_decision(view, carrier_previous)


def test_branch_state_from_a_decision_view_and_the_prefix_positions():
    mission = _mission("scenario3")
    sim = Simulator(mission, 1)
    sim.reset(np.array([0]), _rngs([2]))
    prev = prefix_positions(mission, mission.prefix_steps)[-2]
    state = _branch_state(sim, 0, list(prev))
    s = sim.state
    assert state.time_index == mission.prefix_steps and type(state.time_index) is int
    assert state.steps_remaining == mission.horizon_steps and type(state.steps_remaining) is int
    np.testing.assert_array_equal(state.carrier_position, s.carrier[0])
    np.testing.assert_array_equal(state.carrier_previous, s.carrier_prev[0])
    np.testing.assert_array_equal(state.tma_mean, sim.tma.mean[0])
    np.testing.assert_array_equal(state.tma_cov, sim.tma.cov[0])
    np.testing.assert_array_equal(state.tma_initialized, sim.tma.initialized[0])
    assert state.carrier_position.dtype == float and state.tma_initialized.dtype == bool
    s.carrier[0] += 1.0  # the state holds copies
    assert not np.array_equal(state.carrier_position, s.carrier[0])
    plain = Simulator(_mission("scenario2"), 1)
    plain.reset(np.array([0]), _rngs([2]))
    bare = _branch_state(plain, 0, np.zeros(3))
    assert bare.tma_mean is None and bare.tma_cov is None and bare.tma_initialized is None
    np.testing.assert_array_equal(prefix_positions(mission, 0), [mission.scenario.carrier.position])


def _futures(sim, r, far=()):
    """Target futures (N, R + 1, K, 4) near the carrier (detected), or 60 km away for the
    branches in ``far``, and their draws."""
    sc, n, k = sim.scenario, sim.n, sim.n_targets
    rng = np.random.default_rng(0)
    base = np.asarray(sim.state.carrier[0], dtype=float)
    targets = np.zeros((n, r + 1, k, 4))
    for j in range(n):
        start = np.array([base[0] + 3000.0 + 500.0 * j, -3.0, base[1] + 2000.0, 1.0])
        if j in far:
            start[0] += 60000.0
        for s in range(r + 1):
            targets[j, s, :] = start + s * sc.time_step * np.array([start[1], 0, start[3], 0])
    return targets, rng.standard_normal((n, r, k, 2)), rng.random((n, r, k))


def test_branches_start_from_the_present_and_step_their_own_futures():
    mission = _mission("scenario3")
    sc = mission.scenario
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    present.step(np.array([0]), np.array([mission.lattice.zero_action]))
    state = _branch_state(present, 0, present.state.carrier_prev[0])
    r = state.steps_remaining
    assert r == sc.horizon_steps - 1
    sim = Simulator(mission, 4)
    sim.reset(np.arange(4), _rngs([1, 2, 3, 4]))  # whatever the episodes were
    targets, noise, draws = _futures(sim, r, far=(2,))
    sim.start_branches(state, targets, noise, draws)
    s, t0 = sim.state, state.time_index
    np.testing.assert_array_equal(s.targets[:, t0 : t0 + r + 1], targets)
    np.testing.assert_array_equal(s.meas_noise[:, t0 + 1 : t0 + r + 1], noise)
    np.testing.assert_array_equal(s.detect_draws[:, t0 + 1 : t0 + r + 1], draws)
    for i in range(4):
        np.testing.assert_array_equal(s.carrier[i], state.carrier_position)
        np.testing.assert_array_equal(s.carrier_prev[i], state.carrier_previous)
        assert s.t[i] == t0 and s.controlled[i] == sc.horizon_steps - r
    np.testing.assert_array_equal(sim.tma.initialized, np.tile(state.tma_initialized, (4, 1)))
    for i in range(4):
        np.testing.assert_array_equal(sim.tma.mean[i], state.tma_mean)
        np.testing.assert_array_equal(sim.tma.cov[i], state.tma_cov)
    assert (sim.tma.step_index.reshape(4, -1) == t0).all()
    assert not sim.tma.reinitializations.any()
    check_masks(sim, np.arange(4))
    # the branches step on, each TMA as a bank of one started from the estimate
    hands = []
    for _ in range(4):
        bank = _hand_bank(sim)
        k = np.flatnonzero(state.tma_initialized)
        bank.start_from(k, state.tma_mean[k], state.tma_cov[k], np.full(k.size, t0))
        hands.append(bank)
    for _ in range(r):
        out = sim.step(np.arange(4), np.full(4, mission.lattice.zero_action))
        check_outcome(sim, out)
        for i in range(4):
            _hand_tma_step(sim, hands[i], i, int(s.t[i]), _velocity(sim, i))
            check_bank(sim, i, hands[i])
    assert not s.detected[2].any() and s.detected[[0, 1, 3]].all()


def test_branches_without_a_track_start_one_at_their_first_detection():
    """No track at the present: the general path of the TMA (new tracks in some branches,
    none in a branch that never hears the target, then steps of the new tracks)."""
    mission = _mission("scenario3")
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    state = _branch_state(present, 0, present.state.carrier_prev[0])
    state = BranchState(
        state.time_index,
        state.steps_remaining,
        state.carrier_position,
        state.carrier_previous,
        state.tma_mean,
        state.tma_cov,
        np.zeros_like(state.tma_initialized),
    )
    sim = Simulator(mission, 3)
    r = state.steps_remaining
    targets, noise, draws = _futures(sim, r, far=(1,))
    targets += np.array([present.state.carrier[0, 0], 0, present.state.carrier[0, 1], 0])
    sim.start_branches(state, targets, noise, draws)
    assert not sim.tma.initialized.any()
    hands = [_hand_bank(sim) for _ in range(3)]
    for _ in range(r):
        out = sim.step(np.arange(3), np.full(3, mission.lattice.zero_action))
        for i in range(3):
            rep, fired = _hand_tma_step(sim, hands[i], i, int(sim.state.t[i]), _velocity(sim, i))
            assert out.tma_repaired[i] == rep
            np.testing.assert_array_equal(out.tma_reinitialized[i], fired)
            check_bank(sim, i, hands[i])
    assert sim.tma.initialized[[0, 2]].all() and not sim.tma.initialized[1].any()


def test_branch_states_and_futures_are_checked():
    mission = _mission("scenario3")
    sc = mission.scenario
    sim = Simulator(mission, 2)
    h, total = sc.horizon_steps, sc.total_steps
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    base = _branch_state(present, 0, present.state.carrier_prev[0])

    def at(t0, r, **changes):
        values = dict(vars(base))
        values.update(time_index=t0, steps_remaining=r, **changes)
        return BranchState(**values)

    def futures(r):
        k = sc.n_targets
        return np.zeros((2, r + 1, k, 4)), np.zeros((2, r, k, 2)), np.zeros((2, r, k))

    for t0, r in ((total - h, h), (total - 1, 1), (0, 1)):  # the extremes are accepted
        sim.start_branches(at(t0, r), *futures(r))
        assert (sim.state.t == t0).all() and (sim.state.controlled == h - r).all()
    for t0, r in ((total - h, 0), (total - h - 1, h + 1), (total - 1, 2), (-1, 1)):
        message = (
            f"BranchState: got 'time_index {t0}, steps_remaining {r}'; allowed: 1 <= "
            f"steps_remaining <= {h}, time_index + steps_remaining <= {total}"
        )
        with pytest.raises(ConfigError) as err:
            sim.start_branches(at(t0, r), *futures(max(r, 1)))
        assert str(err.value) == message
    good = futures(2)
    for j, name in enumerate(("targets", "meas_noise", "detect_draws")):
        bad = list(good)
        bad[j] = bad[j][:, :-1]
        with pytest.raises(ConfigError) as err:
            sim.start_branches(at(total - 2, 2), *bad)
        want = f"Simulator.start_branches: {name}: got 'shape {bad[j].shape}'; allowed: "
        want += str(good[j].shape)
        assert str(err.value) == want
    with pytest.raises(ConfigError) as err:
        sim.start_branches(at(total - 2, 2, tma_mean=None), *good)
    assert (
        str(err.value)
        == "BranchState.tma_mean: got None; allowed: the TMA estimates of a TMA scenario"
    )
    for missing in ("tma_cov", "tma_initialized"):
        with pytest.raises(ConfigError, match=r"^BranchState.tma_mean"):
            sim.start_branches(at(total - 2, 2, **{missing: None}), *good)
    nan = base.tma_mean.copy()
    nan[0, 1] = np.nan
    with pytest.raises(ConfigError) as err:
        sim.start_branches(at(total - 2, 2, tma_mean=nan), *good)
    assert (
        str(err.value)
        == f"BranchState.tma_mean[0]: got {nan[0].tolist()!r}; allowed: a finite estimate"
    )
    inf_cov = base.tma_cov.copy()
    inf_cov[0, 2, 2] = np.inf
    with pytest.raises(ConfigError, match=r"^BranchState.tma_mean\[0\]"):
        sim.start_branches(at(total - 2, 2, tma_cov=inf_cov), *good)
    plain = Simulator(_mission("scenario2"), 2)  # no TMA: no estimates needed
    depth = np.array([0.0, 0.0, 100.0])
    bare = BranchState(0, 2, depth, depth.copy())
    k = _mission("scenario2").n_targets
    plain.start_branches(bare, np.zeros((2, 3, k, 4)), np.zeros((2, 2, k, 2)), np.zeros((2, 2, k)))
    assert (plain.state.t == 0).all()


def test_a_carrier_outside_the_limits_holds_course():
    """No feasible move: the mask is the holding fallback (the moves that end closest to the
    limits), flagged; stepping on keeps the fallback until the episode ends."""
    mission = _mission("scenario3")
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    state = _branch_state(present, 0, present.state.carrier_prev[0])
    lo, hi = mission.limits.box
    outside = np.array([hi[0] + 5000.0, 0.0, 300.0])
    state = BranchState(
        state.time_index,
        state.steps_remaining,
        outside,
        outside - [100.0, 0, 0],
        state.tma_mean,
        state.tma_cov,
        state.tma_initialized,
    )
    sim = Simulator(mission, 2)
    targets, noise, draws = _futures(sim, state.steps_remaining)
    sim.start_branches(state, targets, noise, draws)
    assert sim.state.no_feasible_move.all()
    check_masks(sim, np.arange(2))
    assert not sim.state.mask.all()
    for _ in range(state.steps_remaining):
        sim.step(np.arange(2), np.array([np.flatnonzero(m)[0] for m in sim.state.mask]))
        check_masks(sim, np.arange(2))
    assert sim.state.mask.all() and not sim.state.no_feasible_move.any()


def test_an_infeasible_request_is_replaced_by_the_nearest_allowed_move():
    """A carrier at the shallowest depth: the upward moves are masked and replaced by the
    nearest feasible move (ActionLattice.nearest_feasible), flagged as replaced; the inputs
    may be any integer arrays, the outcome's are int64."""
    mission = _mission("scenario3")
    lat = mission.lattice
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    state = _branch_state(present, 0, present.state.carrier_prev[0])
    lo, _ = mission.limits.box
    top = np.array([state.carrier_position[0], state.carrier_position[1], lo[2] + 10.0])
    state = BranchState(
        state.time_index,
        state.steps_remaining,
        top,
        top - [300.0, 0.0, 0.0],
        state.tma_mean,
        state.tma_cov,
        state.tma_initialized,
    )
    sim = Simulator(mission, 3)
    sim.start_branches(state, *_futures(sim, state.steps_remaining))
    mask = sim.state.mask.copy()
    assert not mask.all() and mask.any(axis=1).all()
    requested = np.flatnonzero(~mask[0])[[0, 1, -1]].astype(np.int32)
    p = sim.state.carrier.copy()
    out = sim.step(np.array([2, 0, 1], dtype=np.int32), requested)
    assert out.rows.dtype == np.int64 and out.requested.dtype == np.int64
    assert out.applied.dtype == np.int64
    want = [
        lat.nearest_feasible(int(a), mask[i]) for a, i in zip(requested, [2, 0, 1], strict=True)
    ]
    np.testing.assert_array_equal(out.applied, want)
    assert out.replaced.all()
    for j, i in enumerate([2, 0, 1]):
        d = mission.nominal_displacement(state.time_index)
        np.testing.assert_array_equal(sim.state.carrier[i], p[i] + d + lat.offsets[want[j]])
    again = Simulator(mission, 1)
    first = again.reset(np.array([0], dtype=np.int32), _rngs([6]))
    assert first.rows.dtype == np.int64


def test_the_course_the_velocity_and_the_headings_of_a_turning_carrier():
    """d_0 != d_1 != d_2: the velocity at time 0 is the first step's, the observation's
    sin/cos are those of each step's heading to the last time index, the planner features
    use the displacement of the step they look at."""
    mission = _mission("scenario2", "turning")
    sc = mission.scenario
    assert not np.allclose(mission.nominal[0], mission.nominal[1])
    assert not np.allclose(mission.nominal[1], mission.nominal[2])
    sim = Simulator(mission, 2, "planner")
    rows = np.array([1, 0])
    sim.reset(rows, _rngs([1, 2]))
    dt = sc.time_step
    np.testing.assert_array_equal(sim.carrier_velocity(rows), [mission.nominal[0, :2] / dt] * 2)
    d = 4 + 9 * sc.n_targets
    for step in range(sc.horizon_steps + 1):
        if step:
            sim.step(rows, np.array([0, mission.lattice.n_actions - 1]))
        obs, _ = sim.observation(rows)
        s = sim.state
        b = sim.belief(rows)
        for j, i in enumerate(rows):
            heading = mission.nominal_heading(int(s.t[i]))
            assert obs[j, 1] == np.float32(math.sin(heading))
            assert obs[j, 2] == np.float32(math.cos(heading))
            assert obs[j, 3] == np.float32((sc.horizon_steps - step) / sc.horizon_steps)
        want = np.empty((2, mission.lattice.n_actions))
        for j, i in enumerate(rows):
            want[j] = _independent_features(sim, i, b.mean[j], b.cov[j], b.known[j])
        np.testing.assert_allclose(obs[:, d:], want.astype(np.float32), rtol=1e-6)


def _independent_features(sim, i, mean, cov, known):
    """The planner features of episode i: the mean cost of each move applied from
    p + d_t + offset against F w + K sigma_eps eps of each draw (a known state: L = 0)."""
    mission, s = sim.mission, sim.state
    feats, lat = sim.features, mission.lattice
    t = int(s.t[i])
    xy = np.empty((feats.z0.shape[0], mission.n_targets, 2))
    for q, model in enumerate(mission.target_models):
        assert known[q] and not cov[q].any()
        w1 = mean[q] @ model.transition.T + feats.eps[:, q] @ (model.noise_gain * model.sigma_eps).T
        xy[:, q] = w1[:, [0, 2]]
    applied = [lat.nearest_feasible(a, s.mask[i]) for a in range(lat.n_actions)]
    positions = s.carrier[i] + mission.nominal_displacement(t) + lat.offsets[applied]
    return mission.world.pair_costs(positions, xy).mean(axis=1) / 100.0


def test_two_tracks_per_episode_repairs_and_restarts_are_reported_per_episode():
    """Two targets per episode (the TMA's filters env K + k), against banks of one episode
    driven by hand, through the prefix and the steps: episode 1's track of target 0 is set
    5 km off as soon as it starts (its divergence test restarts it from a window that holds
    its first measurement), its track of target 1 likewise once every track exists, and
    episode 0's track of target 1 gets a covariance without sigma points (its next step
    is repaired); each is reported for its episode and target only."""
    mission = _mission("scenario3", "two")
    sim = Simulator(mission, 2)
    rows = np.array([0, 1])
    hands = {0: _hand_bank(sim), 1: _hand_bank(sim)}
    flags = {"repaired": np.zeros(2, bool), "restarted": np.zeros((2, 2), bool), "armed": []}

    def set_both(i, k, x, p):
        sim.tma.set_state([2 * i + k], x[None], p[None])
        hands[i].set_state([k], x[None], p[None])

    def each(out):
        for j, i in enumerate(out.rows.tolist()):
            t = int(sim.state.t[i])
            rep, fired = _hand_tma_step(sim, hands[i], i, t, _velocity(sim, i))
            assert out.tma_repaired[j] == rep
            np.testing.assert_array_equal(out.tma_reinitialized[j], fired)
            check_bank(sim, i, hands[i])
            flags["repaired"][i] |= rep
            flags["restarted"][i] |= fired
        t = int(sim.state.t[0])
        off = np.array([0.0, 0.0, 5000.0, 0.0, 0.0])  # across the line of sight
        tight = np.diag([100.0, 0.01, 100.0, 0.01, 0.01])
        if sim.tma.initialized[1, 0] and "first" not in flags["armed"]:
            flags["armed"].append("first")
            set_both(1, 0, sim.tma.mean[1, 0] + off, tight)
        if "all" in flags["armed"] and "bad" not in flags["armed"]:  # no sigma points
            flags["armed"].append("bad")
            set_both(0, 1, sim.tma.mean[0, 1].copy(), np.diag([-1e6, 1.0, 1.0, 1.0, 1.0]))
        if sim.tma.initialized.all() and "all" not in flags["armed"]:
            # every track exists: the usual step of all filters at once from now on
            flags["armed"].append("all")
            flags["t_all"] = t
            set_both(1, 1, sim.tma.mean[1, 1] + off, tight)

    sim.reset(rows, _rngs([3, 4]), each)
    assert sim.tma.initialized.all()
    for _ in range(3):
        each(sim.step(rows, np.full(2, mission.lattice.zero_action)))
    assert flags["t_all"] <= 19  # 4 updates before the end: the restart is the usual step's
    assert flags["repaired"][0] and flags["restarted"][1].all()


def test_a_branch_with_one_track_repairs_it_while_the_other_target_has_none():
    """The general path of the TMA (a target without a track): the tracked target's
    covariance has no sigma points, so its first step is repaired, in every branch."""
    mission = _mission("scenario3", "two")
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    state = _branch_state(present, 0, present.state.carrier_prev[0])
    bad = state.tma_cov.copy()
    bad[0] = np.diag([-1e6, 1.0, 1.0, 1.0, 1.0])
    state = BranchState(
        state.time_index,
        state.steps_remaining,
        state.carrier_position,
        state.carrier_previous,
        state.tma_mean,
        bad,
        np.array([True, False]),
    )
    sim = Simulator(mission, 3)
    targets, noise, draws = _futures(sim, state.steps_remaining, far=(0, 1, 2))
    sim.start_branches(state, targets, noise, draws)
    hands = []
    for _ in range(3):
        bank = _hand_bank(sim)
        bank.start_from([0], state.tma_mean[:1], bad[:1], np.array([state.time_index]))
        hands.append(bank)
    out = sim.step(np.arange(3), np.full(3, mission.lattice.zero_action))
    for i in range(3):
        rep, fired = _hand_tma_step(sim, hands[i], i, int(sim.state.t[i]), _velocity(sim, i))
        assert rep and out.tma_repaired[i]
        np.testing.assert_array_equal(out.tma_reinitialized[i], fired)
        check_bank(sim, i, hands[i])
    assert not sim.tma.initialized[:, 1].any()


def test_the_target_hears_the_carrier_just_above_its_threshold():
    """A target placed where the carrier's counter signal excess is in (0, 1] dB: it
    detects the carrier (the threshold is SE > 0, not 1 dB above)."""
    mission = _mission("scenario5")
    sc = mission.scenario
    present = Simulator(mission, 1)
    present.reset(np.array([0]), _rngs([6]))
    state = _branch_state(present, 0, present.state.carrier_prev[0])
    t0 = state.time_index
    p1 = state.carrier_position + mission.nominal_displacement(t0)
    sim = Simulator(mission, 2)
    offset = _signal_excess(sc.target_sonar, sc.carrier.source_level, 0.0)
    ranges = np.linspace(500.0, 39000.0, 77001)
    cs = mission.world.cs_fields[0].tl(ranges, np.full(ranges.size, p1[2]))
    margin = offset - cs  # the counter signal excess at each range
    near = np.flatnonzero((margin > 0.2) & (margin < 0.8))
    assert near.size
    r = ranges[near[0]]
    targets, noise, draws = _futures(sim, state.steps_remaining)
    targets[0, 1, 0] = [p1[0] + r, 0.0, p1[1], 0.0]
    sim.start_branches(state, targets, noise, draws)
    out = sim.step(np.arange(2), np.full(2, mission.lattice.zero_action))
    check_outcome(sim, out)
    assert 0.0 < out.counter_signal_excess[0, 0] <= 1.0 and out.counter_detected[0, 0]


def test_a_branch_state_from_any_numbers_is_float_and_bool():
    info = {
        "time_index": np.int32(5),
        "steps_remaining": 2.0,
        "carrier_position": [1, 2, 3],
        "tma_mean": [[1, 2, 3, 4, 5]],
        "tma_cov": np.eye(5, dtype=np.int64)[None],
        "tma_initialized": [1],
    }
    state = BranchState.from_decision(info, [0, 0, 1])
    assert type(state.time_index) is int and type(state.steps_remaining) is int
    for value in (state.carrier_position, state.carrier_previous, state.tma_mean, state.tma_cov):
        assert value.dtype == np.float64
    assert state.tma_initialized.dtype == bool and state.tma_initialized.tolist() == [True]
    info["carrier_position"] = np.array([1.0, 2.0, 3.0])
    again = BranchState.from_decision(info, [0, 0, 1])
    info["carrier_position"][0] = 9.0  # copies
    assert again.carrier_position[0] == 1.0
