"""The experiments layer: what measures the policies (may import them, never the reverse).

The episode loop (``evaluation``), statistics, parallel jobs, experiment files and the RL
models' manifest, ``bot compare`` and its report, and the Optuna studies (``tuning*``).
"""
