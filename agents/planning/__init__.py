"""The paper's planner and its parts (a policy layer: never imports ``agents.experiments``).

Which module holds which of Algorithms 1-4: the table at the top of docs/method.md.
"""
