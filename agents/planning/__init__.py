"""The paper's planner and its parts (a policy layer: never imports ``agents.experiments``).

* :mod:`~agents.planning.quantization` - Algorithm 1, extended CLVQ of the target chain, and its
  metrics (settings in :mod:`~agents.planning.quantizer_config`, the result in
  :mod:`~agents.planning.quantized_chain`, kernels in :mod:`~agents.planning.vq_kernels`,
  Gaussian-law grids in :mod:`~agents.planning.gaussian_grids` and
  :mod:`~agents.planning.normal_1d`);
* :mod:`~agents.planning.dp` - Algorithm 2, backward DP on the carrier lattice x grids;
* :mod:`~agents.planning.lattice_mdp` - a planning window's lattice, samples and costs;
* :mod:`~agents.planning.planner` - Algorithms 3-4, the receding-horizon planner.
"""
