"""RL baselines with stable-baselines3 and sb3-contrib (a policy layer).

* :mod:`~agents.rl.algorithms` - the algorithm names and their SB3 classes;
* :mod:`~agents.rl.hyperparameters` - zoo-style YAML files and the run settings;
* :mod:`~agents.rl.train` - ``bot train``: one training run into a run folder;
* :mod:`~agents.rl.policy` - a trained model as an agent (``ALGO:PATH``).
"""
