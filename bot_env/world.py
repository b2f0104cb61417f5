"""The scenario's world model: acoustics between the platforms, limits, costs.

The simulator evaluates it for its episodes' states (:meth:`World.state_losses`), the planner
for many (carrier position, target state) pairs (:meth:`World.pair_costs`): both through the
same numba lookup and cost (:mod:`bot_env.acoustics.kernels`), so the planner's MDP is the
env's model, to the last bit.

Loss terms for target k at horizontal range r, carrier depth z_c and target depth z_k:

* ``C^W_k`` — TL from the target (source at z_k, its tonal frequency) to the carrier at z_c;
* ``C^S_k`` — TL from the carrier (source at z_c, its radiated frequency) to the target at z_k.
  In a range-independent ocean, reciprocity makes this the field of a source at z_k read at
  z_c, so every loss of an episode comes from 2 fields per target.

Range dependence: a field's bathymetry is taken along range from its source (the same in every
direction), and the carrier's floor limit uses the shallowest floor depth.
"""

from __future__ import annotations

import numpy as np

from bot_env.acoustics.cache import FieldCache
from bot_env.acoustics.field import FieldLookupError, TLField
from bot_env.acoustics.loss_model import TransmissionLossModel, build_fields
from bot_env.scenario import Scenario
from bot_env.scenario.config import operating_limits


class World:
    """Acoustics, limits and cost of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    cache : FieldCache, None or False
        TL field cache (default: the user's disk cache; False: none).
    progress : bool or None
        A bar over the fields to compute (:func:`~bot_env.acoustics.loss_model.build_fields`).
    """

    def __init__(
        self,
        scenario: Scenario,
        cache: FieldCache | bool | None = None,
        progress: bool | None = None,
    ) -> None:
        self.scenario = scenario
        self._cache_arg = cache
        sc = scenario
        car = sc.carrier
        self.limits = operating_limits(car, sc.ocean, sc.x_range, sc.y_range)
        self.lattice = car.lattice
        freqs = dict.fromkeys([*(t.tonal_frequency for t in sc.targets), car.radiated_frequency])
        models = {
            hz: TransmissionLossModel(sc.ocean, hz, grid=sc.grid, settings=sc.solver, cache=cache)
            for hz in freqs
        }
        self.target_loss_models = [models[t.tonal_frequency] for t in sc.targets]
        self.carrier_loss_model = models[car.radiated_frequency]
        self.target_depths = np.array([t.depth for t in sc.targets])
        # C^W fields (source at the target) and, with reciprocity, C^S fields too, built
        # together so that a cold cache shows one bar over all of them (build_fields)
        self.reciprocal = self.carrier_loss_model.use_reciprocity
        requests = [(m, t.depth) for m, t in zip(self.target_loss_models, sc.targets, strict=True)]
        if self.reciprocal:
            requests += [(self.carrier_loss_model, t.depth) for t in sc.targets]
        fields = build_fields(requests, progress=progress)
        n_targets = len(sc.targets)
        self.cw_fields: list[TLField] = fields[:n_targets]
        self.cs_fields: list[TLField] | None = fields[n_targets:] if self.reciprocal else None

    def __getstate__(self) -> dict:
        """Only the scenario and the cache setting: unpickling reloads the TL fields."""
        return {"scenario": self.scenario, "cache": self._cache_arg}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["scenario"], cache=state["cache"])  # type: ignore[misc]

    def losses(
        self, carrier_xyz: np.ndarray, target_xy: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``C^W`` and ``C^S`` (dB) for carrier positions and target positions.

        Parameters
        ----------
        carrier_xyz : np.ndarray, shape (..., 3)
            Carrier positions (m).
        target_xy : np.ndarray, shape (..., K, 2)
            Horizontal positions (m) of the K targets, broadcast against the carrier.

        Returns
        -------
        (cw, cs) : two np.ndarray of shape (..., K)
        """
        c = np.asarray(carrier_xyz, dtype=float)[..., None, :]
        w = np.asarray(target_xy, dtype=float)
        r = np.hypot(w[..., 0] - c[..., 0], w[..., 1] - c[..., 1])
        zc = np.broadcast_to(c[..., 2], r.shape)
        cw = np.empty(r.shape)
        cs = np.empty(r.shape)
        for k in range(self.scenario.n_targets):
            cw[..., k] = self.cw_fields[k].tl(r[..., k], zc[..., k])
            if self.cs_fields is not None:
                cs[..., k] = self.cs_fields[k].tl(r[..., k], zc[..., k])
            else:
                cs[..., k] = self.carrier_loss_model.loss(
                    zc[..., k], self.target_depths[k], r[..., k]
                )
        return cw, cs

    def stage_cost(self, carrier_xyz: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
        """Stage cost (dB) for broadcastable carrier (..., 3) and target (..., K, 2) positions."""
        cw, cs = self.losses(carrier_xyz, target_xy)
        return self.scenario.cost.stage_cost(cw, cs)

    def pair_costs(self, positions: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
        """Stage cost (dB) of every carrier position against every target state.

        Parameters
        ----------
        positions : np.ndarray, shape (P, 3)
            Carrier positions (m).
        target_xy : np.ndarray, shape (S, K, 2)
            Target horizontal positions (m).

        Returns
        -------
        np.ndarray, shape (P, S)
            ``stage_cost(positions[:, None], target_xy[None])``, by the numba kernel when the
            fields pack (:meth:`packed_fields`).
        """
        positions = np.ascontiguousarray(positions, dtype=float)
        target_xy = np.ascontiguousarray(target_xy, dtype=float)
        packed = self.packed_fields()
        if packed is None:
            return self.stage_cost(positions[:, None, :], target_xy[None, :, :, :])
        from bot_env.acoustics.kernels import pair_costs_kernel

        return pair_costs_kernel(positions, target_xy, *packed)

    def pair_cost_means(self, positions: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
        """Per carrier position, the mean stage cost (dB) over the target states.

        Parameters
        ----------
        positions, target_xy : np.ndarray, shapes (P, 3) and (S, K, 2)
            As for :meth:`pair_costs`.

        Returns
        -------
        np.ndarray, shape (P, 1)
            ``pair_costs(positions, target_xy).mean(axis=1, keepdims=True)`` to the last bit,
            without the (P, S) matrix when the fields pack.
        """
        positions = np.ascontiguousarray(positions, dtype=float)
        target_xy = np.ascontiguousarray(target_xy, dtype=float)
        packed = self.packed_fields()
        if packed is None:
            return self.pair_costs(positions, target_xy).mean(axis=1, keepdims=True)
        from bot_env.acoustics.kernels import pair_cost_means_kernel

        return pair_cost_means_kernel(positions, target_xy, *packed)

    def pair_cost_group_sums(
        self, positions: np.ndarray, target_xy: np.ndarray, groups: np.ndarray, n_groups: int
    ) -> np.ndarray:
        """Per carrier position, the summed stage cost (dB) of each group of target states.

        Parameters
        ----------
        positions, target_xy : np.ndarray, shapes (P, 3) and (S, K, 2)
            As for :meth:`pair_costs`.
        groups : np.ndarray of int, shape (S,)
            Group of each state (e.g. its quantization cell), in ``[0, n_groups)``.
        n_groups : int
            Number of groups G.

        Returns
        -------
        np.ndarray, shape (P, G)
            ``np.bincount`` over :meth:`pair_costs` per position, to the last bit.
        """
        positions = np.ascontiguousarray(positions, dtype=float)
        target_xy = np.ascontiguousarray(target_xy, dtype=float)
        groups = np.ascontiguousarray(groups, dtype=np.int64)
        packed = self.packed_fields()
        if packed is None:
            costs = self.pair_costs(positions, target_xy)
            n_p = positions.shape[0]
            flat = (np.arange(n_p)[:, None] * n_groups + groups[None, :]).ravel()
            sums = np.bincount(flat, weights=costs.ravel(), minlength=n_p * n_groups)
            return sums.reshape(n_p, n_groups)
        from bot_env.acoustics.kernels import pair_cost_group_sums_kernel

        return pair_cost_group_sums_kernel(positions, target_xy, groups, int(n_groups), *packed)

    def state_losses(
        self, carrier_xyz: np.ndarray, target_xy: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``C^W``, ``C^S`` (dB, (n, K)) and the stage cost (dB, (n,)) of n states.

        Parameters
        ----------
        carrier_xyz : np.ndarray, shape (n, 3)
            Carrier positions (m).
        target_xy : np.ndarray, shape (n, K, 2)
            The K targets' horizontal positions (m) in each state.

        Raises
        ------
        FieldLookupError
            If a position is not finite.

        Notes
        -----
        A numba kernel when the fields pack, else :meth:`losses`: the same lookup and cost.
        """
        carrier = np.ascontiguousarray(carrier_xyz, dtype=float)
        xy = np.ascontiguousarray(target_xy, dtype=float)
        packed = self.packed_fields()
        if packed is None:
            cw, cs = self.losses(carrier, xy)
            return cw, cs, self.scenario.cost.stage_cost(cw, cs)
        from bot_env.acoustics.kernels import state_losses_kernel

        cw, cs, cost, finite = state_losses_kernel(carrier, xy, *packed)
        if not finite:
            raise FieldLookupError("World.state_losses: positions must be finite; got NaN or inf")
        return cw, cs, cost

    def packed_fields(self) -> tuple | None:
        """The kernels' packed fields and cost (:mod:`bot_env.acoustics.kernels`), made once.

        None when the fields are not on one grid or reciprocity does not hold (``C^S`` then
        needs a field per carrier depth).
        """
        if "_packed" in self.__dict__:
            return self.__dict__["_packed"]
        packed = None
        fields = self.cw_fields + (self.cs_fields or [])
        ref = fields[0]
        same_grid = all(
            f.values.shape == ref.values.shape
            and np.array_equal(f.ranges, ref.ranges)
            and np.array_equal(f.depths, ref.depths)
            for f in fields
        )
        if self.cs_fields is not None and same_grid:
            cost = self.scenario.cost
            packed = (
                np.stack([f.values for f in self.cw_fields]).astype(float),
                np.stack([f.values for f in self.cs_fields]).astype(float),
                np.array([ref.range_step, ref.depth_step, ref.max_range, ref.max_depth]),
                np.array([f.absorption_db_per_m for f in self.cw_fields]),
                np.array([f.absorption_db_per_m for f in self.cs_fields]),
                np.array(cost.weights, dtype=float),
                cost.hide_parameters(),
            )
        self._packed = packed
        return packed
