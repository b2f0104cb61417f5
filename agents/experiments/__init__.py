"""The experiments layer: what measures the policies (may import them, never the reverse).

* :mod:`~agents.experiments.evaluation` - the episode loop (the agent-env seam), jobs;
* :mod:`~agents.experiments.statistics` - CIs, paired differences, summary rows;
* :mod:`~agents.experiments.parallel` - local processes or Ray;
* :mod:`~agents.experiments.experiment` - experiment files (``configs/experiments``);
* :mod:`~agents.experiments.manifest` - the committed RL models and their seeds;
* :mod:`~agents.experiments.compare` - ``bot compare``;
* :mod:`~agents.experiments.tuning` - Optuna studies of the RL baselines' hyperparameters (its
  settings, search space, trials and record files in the ``tuning_*`` modules);
* :mod:`~agents.experiments.report`, :mod:`~agents.experiments.report_sections`,
  :mod:`~agents.experiments.figures`, :mod:`~agents.experiments.media` - the report.
"""
