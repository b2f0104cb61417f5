"""The deciders, then what measures them, in layers that import one way (docs/architecture.md).

Policies (never import the experiments layer): :mod:`agents.base` (the interface, no control,
random), :mod:`agents.baselines`, :mod:`agents.planning`, :mod:`agents.rl` and
:mod:`agents.registry` (agents by name and options). Experiments: :mod:`agents.experiments`.
Presentation: :mod:`agents.cli`, the ``bot`` command.

An agent decides from the observation and the decision view of ``info`` that each step
returns (:mod:`bot_env.envs.decision_view`), with the scenario's static model
(:class:`bot_env.mission.Mission`); only the clairvoyant oracle reads the truth.
"""
