"""The deciders, then what measures them, in layers that import one way.

Policies (decide in an env; never import the experiments layer):

* :mod:`agents.base` - the :class:`~agents.base.Agent` interface, no control, random;
* :mod:`agents.baselines` - greedy, best fixed depth, certainty-equivalent MPC, the oracle;
* :mod:`agents.planning` - the paper's quantized-MDP planner and its parts;
* :mod:`agents.rl` - RL baselines: training (stable-baselines3) and trained models as agents;
* :mod:`agents.registry` - agents by name and options (``make_agent``).

Experiments (measure the policies): :mod:`agents.experiments` - evaluation, statistics,
parallel runner, experiment files, RL manifest, comparison, report and figures.

Presentation: :mod:`agents.cli`, the ``bot`` command, one module per subcommand.

An agent decides from the observation and the decision view of ``info`` that each step
returns (:mod:`bot_env.envs.decision_view`), with the scenario's static model
(:class:`bot_env.mission.Mission`); only the clairvoyant oracle reads the truth.
"""
