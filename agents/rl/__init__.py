"""RL baselines with stable-baselines3 and sb3-contrib (a policy layer).

* :mod:`~agents.rl.algorithms` - the algorithm names and their SB3 classes;
* :mod:`~agents.rl.hyperparameters` - hyperparameter files in rl-zoo3's format, run settings;
* :mod:`~agents.rl.zoo` - rl-zoo3's strings and run folders, parsed without running code;
* :mod:`~agents.rl.train` - ``bot train``, from the pieces of ``training_envs``,
  ``training_models`` and ``training_callbacks``;
* :mod:`~agents.rl.vec_adapter` - the native vector env as an SB3 ``VecEnv``;
* :mod:`~agents.rl.policy` - a trained model as an agent (``ALGO:PATH``), checked and loaded by
  :mod:`~agents.rl.model_loading` from its run record (:mod:`~agents.rl.run_records`).
"""
