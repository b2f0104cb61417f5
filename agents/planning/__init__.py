"""The paper's planner and its parts (a policy layer: never imports ``agents.experiments``).

* :mod:`~agents.planning.quantization` - Algorithm 1, extended CLVQ of the target chain;
* :mod:`~agents.planning.dp` - Algorithm 2, backward DP on the carrier lattice x grids;
* :mod:`~agents.planning.lattice_mdp` - a planning window's lattice, samples and costs;
* :mod:`~agents.planning.planner` - Algorithms 3-4, the receding-horizon planner.
"""
