"""A scenario in words: its key numbers (for reports and ``bot`` output)."""

from __future__ import annotations

from bot_env.scenario.config import Scenario


def tma_process_noise(scenario: Scenario) -> list[tuple[str, float, bool]]:
    """Per target: (name, the filter's process noise in m/s^2, whether ``tma.sigma_eps`` set it).

    The filter assumes each target's own ``sigma_eps`` unless the scenario overrides it with
    ``tma.sigma_eps`` (a deliberately mismatched filter). Empty without TMA.
    """
    if scenario.tma is None:
        return []
    override = scenario.tma.sigma_eps
    return [
        (t.name, t.model.sigma_eps if override is None else float(override), override is not None)
        for t in scenario.targets
    ]


def describe_scenario(scenario: Scenario) -> str:
    """A one-paragraph summary of a scenario's key numbers (for reports and ``bot`` output)."""
    sc = scenario
    lat = sc.carrier.lattice
    parts = [
        f"{sc.name}: {sc.n_targets} target(s), {sc.horizon_steps} controlled steps of "
        f"{sc.time_step:g} s after {sc.prefix_steps} filtering-only steps",
        f"ocean {sc.ocean.name}",
        f"{lat.n_actions} moves (steps {list(lat.step)} m, half-widths {list(lat.half_width)})",
        f"cost {sc.cost.kind}",
        f"target state: {'known' if sc.state_source == 'true' else 'TMA (UKF)'}",
    ]
    noise = tma_process_noise(sc)
    if noise:
        text = ", ".join(
            f"{name} {value:g} m/s^2" + (" (override: tma.sigma_eps)" if set_ else "")
            for name, value, set_ in noise
        )
        if not any(set_ for _, _, set_ in noise):
            text += " (from the target models)"
        parts.append(f"TMA process noise {text}")
    return "; ".join(parts) + "."
