"""The simulation core: each relation against an independent computation written in the test.

The carrier's motion and the targets' NCV law written out, the passive sonar equation both ways
written out, the cost from the fields and the paper's hide factor, and the core's central
property: an episode does not depend on the batch it runs in.
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils import seeding

import bot_env  # noqa: F401
from bot_env.envs.bot_env import load_mission
from bot_env.sim import Simulator

SCENARIOS = ["scenario1", "scenario2", "scenario3", "scenario4", "scenario5"]


def _rngs(seeds):
    return [seeding.np_random(s)[0] for s in seeds]


def _play(sim, rows, seeds, actions_seed, steps):
    """Reset ``rows`` with ``seeds`` and take random moves; (outcomes, observations) per time."""
    out = [sim.reset(rows, _rngs(seeds))]
    obs = [sim.observation(rows)[0]]
    rng = np.random.default_rng(actions_seed)
    for _ in range(steps):
        acts = np.array([rng.choice(np.flatnonzero(m)) for m in sim.state.mask[rows]])
        out.append(sim.step(rows, acts))
        obs.append(sim.observation(rows)[0])
    return out, obs


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_an_episode_does_not_depend_on_its_batch(scenario):
    """Episodes 0..3 of a simulator of 4, stepped together, equal 4 simulators of one with the
    same seeds and moves, bit for bit: outcomes, observations, TMA and state."""
    mission = load_mission(scenario, {"horizon_steps": 6})
    seeds = [11, 12, 13, 14]
    batch = Simulator(mission, 4)
    b_out, b_obs = _play(batch, np.arange(4), seeds, 0, 6)
    moves = [out.requested for out in b_out[1:]]  # the batch's moves, replayed one by one
    for i, seed in enumerate(seeds):
        one = Simulator(mission, 1)
        o = [one.reset(np.array([0]), _rngs([seed]))]
        obs = [one.observation(np.array([0]))[0]]
        for a in moves:
            o.append(one.step(np.array([0]), a[[i]]))
            obs.append(one.observation(np.array([0]))[0])
        for got, want in zip(o, b_out, strict=True):
            for field in ("cost", "cw", "cs", "signal_excess", "detected", "tma_reinitialized"):
                np.testing.assert_array_equal(getattr(got, field)[0], getattr(want, field)[i])
        for got, want in zip(obs, b_obs, strict=True):
            np.testing.assert_array_equal(got[0], want[i])
        np.testing.assert_array_equal(one.state.carrier[0], batch.state.carrier[i])
        if one.tma is not None:
            np.testing.assert_array_equal(one.tma.mean[0], batch.tma.mean[i])
            np.testing.assert_array_equal(one.tma.cov[0], batch.tma.cov[i])


def test_the_motion_of_carrier_and_targets_written_out():
    """p_{t+1} = p_t + d_t + a (the nominal course plus the lattice move) and the targets'
    w_{t+1} = F w_t + K sigma eps_t from their initial law, with the draws of the episode's
    generator in their documented order."""
    mission = load_mission("scenario3", {"horizon_steps": 4})
    sc = mission.scenario
    sim = Simulator(mission, 1)
    rows = np.array([0])
    sim.reset(rows, _rngs([5]))
    # the draws, in order: 4 standard normals per target, then the accelerations
    rng = seeding.np_random(5)[0]
    z = np.stack([rng.standard_normal(4) for _ in sc.targets])
    eps = rng.standard_normal((sc.total_steps, sc.n_targets, 2))
    for k, tgt in enumerate(sc.targets):
        vals, vecs = np.linalg.eigh(tgt.initial_cov)
        w = tgt.initial_mean + vecs @ (np.sqrt(np.clip(vals, 0, None)) * z[k])
        f, g = tgt.model.transition, tgt.model.noise_gain * tgt.model.sigma_eps
        for t in range(sc.total_steps + 1):
            np.testing.assert_allclose(sim.state.targets[0, t, k], w, rtol=1e-12, atol=1e-9)
            if t < sc.total_steps:
                w = f @ w + g @ eps[t, k]
    p = sim.state.carrier[0].copy()
    t = int(sim.state.t[0])
    move = int(np.flatnonzero(sim.state.mask[0])[0])
    sim.step(rows, np.array([move]))
    expected = p + mission.nominal[t] + mission.lattice.offsets[move]
    np.testing.assert_array_equal(sim.state.carrier[0], expected)
    np.testing.assert_array_equal(sim.state.carrier_prev[0], p)
    np.testing.assert_allclose(
        sim.carrier_velocity(rows)[0], (expected - p)[:2] / sc.time_step, rtol=1e-12
    )


@pytest.mark.parametrize("scenario", ["scenario2", "scenario5"])
def test_the_sonar_equation_both_ways_and_the_cost_written_out(scenario):
    """SE = SL - TL - (NL - DI) - DT at the carrier's sonar for each target's tonal (C^W), and
    at each target's sonar for the carrier's noise (C^S); detection is SE > 0 (or the draw
    below Pd); the cost is sum_k alpha_k C^W_k (times the paper's hide factor f(C^S_k))."""
    mission = load_mission(scenario, {"horizon_steps": 3})
    sc = mission.scenario
    sim = Simulator(mission, 2)
    rows = np.arange(2)
    outs = [sim.reset(rows, _rngs([1, 2]))]
    for _ in range(3):
        acts = np.array([np.flatnonzero(m)[-1] for m in sim.state.mask])
        outs.append(sim.step(rows, acts))
    eq, teq = sc.sonar.equation, sc.target_sonar
    for out in outs:
        sl = np.array([t.source_level for t in sc.targets])
        se = sl - out.cw - (eq.noise_level - eq.directivity_index) - eq.detection_threshold
        np.testing.assert_allclose(out.signal_excess, se, rtol=0, atol=1e-9)
        noise_t = teq.noise_level - teq.directivity_index
        cse = sc.carrier.source_level - out.cs - noise_t - teq.detection_threshold
        np.testing.assert_allclose(out.counter_signal_excess, cse, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(out.counter_detected, cse > 0.0)
        if eq.se_sigma_db == 0.0:
            np.testing.assert_array_equal(out.detected, se > 0.0)
        weights = np.asarray(sc.cost.weights)
        if sc.cost.kind == "detection":
            cost = (weights * out.cw).sum(axis=1)
        else:
            h = sc.cost.hide
            f = np.interp(out.cs, [h.low_db, h.high_db], [1.0, h.epsilon])
            np.testing.assert_allclose(out.hide_factor, f, rtol=1e-12)
            cost = (weights * out.cw * f).sum(axis=1)
        np.testing.assert_allclose(out.cost, cost, rtol=1e-12)


def test_the_belief_is_the_truth_or_the_tma_never_the_truth_with_tma():
    known = Simulator(load_mission("scenario1", {"horizon_steps": 2}), 1)
    rows = np.array([0])
    known.reset(rows, _rngs([3]))
    b = known.belief(rows)
    mean, cov, k = b.mean, b.cov, b.known
    np.testing.assert_array_equal(mean[0], known.state.present_targets(rows)[0])
    assert not cov.any() and k.all()
    tma = Simulator(load_mission("scenario3", {"horizon_steps": 2}), 1)
    tma.reset(rows, _rngs([3]))
    b = tma.belief(rows)
    mean, cov, k = b.mean, b.cov, b.known
    assert k.all()  # the 22-minute prefix started the track
    np.testing.assert_array_equal(mean[0], tma.tma.mean[0, :, :4])
    assert not np.array_equal(mean[0], tma.state.present_targets(rows)[0])
