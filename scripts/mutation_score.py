"""The mutation score of `make mutation`, per module, from mutmut's results in mutants/.

mutmut 3 keeps one ``<module>.py.meta`` (JSON) per mutated file, with the exit code of the
tests on each mutant (mutmut's own reading: 1 and 3 killed, 0 survived);
``scripts/mutate_kernels.py`` writes the same for the numba kernels and module constants
mutmut skips, under ``mutants/njit/`` (their rows: ``njit/<path>``). The score counts the
mutants that change behaviour: the equivalent and message-only mutants listed in
``EXCLUDED`` below (with why; docs/validation.md, "Mutation testing") are left out of both
the killed and the total. A listed mutant that mutmut no longer generates, or that is killed,
is reported, so the list cannot silently go stale.

Usage: ``python scripts/mutation_score.py [--mutants mutants] [--list]`` after ``mutmut run``
(``--list``: the excluded mutants as a Markdown list).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KILLED = {1, 3}
SURVIVED = {0}

# dtype=float dropped or None: every caller passes float64 (or integer) arrays, and the numba
# kernels read them into float64 values, so the result is bit for bit the same
DTYPE = "equivalent: dtype=float dropped; float64/integer inputs give the same floats"
# numpy >= 2 reads any negative size as the one unknown dimension
RESHAPE = "equivalent: reshape(-2) is reshape(-1)"
MESSAGE = "message-only: the text of an error that is still raised"
MIXED = (
    "equivalent: one of two operands left unconverted; the other is float64, so numpy and "
    "numba promote the arithmetic to float64 (both left as float32: "
    "the float32 tests fail)"
)
BROADCAST = (
    "equivalent: the output shape from a subset of (dx, dy, ux, k): dx and dy share one "
    "shape, k's is within dx's, and None broadcasts as a scalar"
)
ZIP = "equivalent: zip(strict=True) of sequences whose lengths are checked before"
NAN_IGNORED = (
    "equivalent: NaN in place of the worst value at infeasible points; the backup's strict "
    "comparison never picks it and starts from the worst value"
)

#: the simulation core's index arrays: every caller passes int64 rows, and numba's kernels and
#: numpy's indexing read any integer array alike
ROWS = "equivalent: dtype=np.int64 dropped from the rows; they are integer index arrays already"
UNUSED = "equivalent: a scratch buffer one entry larger; the extra entry is never read"

EXCLUDED: dict[str, str] = {
    # bot_env/costs.py
    "bot_env.costs.xǁHideFactorǁ__call____mutmut_3": DTYPE,
    "bot_env.costs.xǁHideFactorǁ__call____mutmut_5": DTYPE,
    "bot_env.costs.xǁHideFactorǁ__call____mutmut_10": RESHAPE,
    "bot_env.costs.xǁCostConfigǁfrom_dict__mutmut_64": (
        "equivalent: |sum - 1| >= 1e-9 instead of > 1e-9 differs only at a sum exactly 1e-9 "
        "from 1, which float sums of weights do not hit"
    ),
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_7": DTYPE,
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_9": DTYPE,
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_11": DTYPE,
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_13": DTYPE,
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_32": RESHAPE,
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_39": RESHAPE,
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_41": DTYPE + " (weights are floats)",
    "bot_env.costs.xǁCostConfigǁstage_cost__mutmut_43": DTYPE + " (weights are floats)",
    # bot_env/acoustics/sonar.py
    "bot_env.acoustics.sonar.xǁPassiveSonarǁsignal_excess__mutmut_7": DTYPE,
    "bot_env.acoustics.sonar.xǁPassiveSonarǁsignal_excess__mutmut_9": DTYPE,
    "bot_env.acoustics.sonar.xǁPassiveSonarǁdetection_probability__mutmut_3": DTYPE,
    "bot_env.acoustics.sonar.xǁPassiveSonarǁdetection_probability__mutmut_5": DTYPE,
    "bot_env.acoustics.sonar.xǁPassiveSonarǁdetection_probability__mutmut_8": (
        "equivalent: astype(None) is astype(float64)"
    ),
    # bot_env/models/measurement.py
    "bot_env.models.measurement.x_wrap_angle__mutmut_3": DTYPE,
    "bot_env.models.measurement.x_wrap_angle__mutmut_5": DTYPE,
    "bot_env.models.measurement.x_wrap_angle__mutmut_11": RESHAPE,
    "bot_env.models.measurement.x_measurement_function__mutmut_3": MIXED,
    "bot_env.models.measurement.x_measurement_function__mutmut_5": MIXED,
    "bot_env.models.measurement.x_measurement_function__mutmut_8": MIXED,
    "bot_env.models.measurement.x_measurement_function__mutmut_10": MIXED,
    "bot_env.models.measurement.x_measurement_function__mutmut_43": RESHAPE,
    "bot_env.models.measurement.x_measurement_function__mutmut_57": RESHAPE,
    # bot_env/models/sensor.py: the numba kernel copies every input into float64 buffers
    "bot_env.models.sensor.xǁPassiveSonarSensorǁ__init____mutmut_5": DTYPE,
    "bot_env.models.sensor.xǁPassiveSonarSensorǁ__init____mutmut_7": DTYPE,
    "bot_env.models.sensor.xǁPassiveSonarSensorǁ__init____mutmut_25": DTYPE,
    "bot_env.models.sensor.xǁPassiveSonarSensorǁ__init____mutmut_27": DTYPE,
    "bot_env.models.sensor.xǁPassiveSonarSensorǁsignal_excess__mutmut_3": DTYPE,
    "bot_env.models.sensor.xǁPassiveSonarSensorǁsignal_excess__mutmut_5": DTYPE,
    **{
        f"bot_env.models.sensor.xǁPassiveSonarSensorǁmeasure_rows__mutmut_{i}": DTYPE
        for i in range(22, 41, 2)
    },
    # bot_env/tma/pcrlb.py
    "bot_env.tma.pcrlb.x_measurement_jacobian__mutmut_8": MIXED,
    "bot_env.tma.pcrlb.x_measurement_jacobian__mutmut_10": MIXED,
    "bot_env.tma.pcrlb.x_measurement_jacobian__mutmut_13": MIXED,
    "bot_env.tma.pcrlb.x_measurement_jacobian__mutmut_15": MIXED,
    **{
        f"bot_env.tma.pcrlb.x_measurement_jacobian__mutmut_{i}": BROADCAST
        for i in (49, 50, 52, 53, 54, 56)
    },
    **{
        f"bot_env.tma.pcrlb.x_tma_pcrlb__mutmut_{i}": (
            "equivalent: dtype=float dropped; measurement_jacobian converts truth and carrier"
        )
        for i in (3, 5, 8, 10)
    },
    "bot_env.tma.pcrlb.x_tma_pcrlb__mutmut_31": (
        "equivalent: carrier[:, :3] for the position; only its columns 0 and 1 are read"
    ),
    # agents/planning/dp.py
    **{
        f"agents.planning.dp.{name}": MESSAGE
        for name in (
            "x__check_half_width__mutmut_4",
            "x_box_shape__mutmut_3",
            "xǁDPSolutionǁ_index__mutmut_6",
            "xǁDPSolutionǁ_index__mutmut_7",
            "xǁDPSolutionǁ_index__mutmut_13",
            "xǁDPSolutionǁ_index__mutmut_42",
            "xǁDPSolutionǁ_index__mutmut_51",
            "xǁDPSolutionǁ_index__mutmut_52",
            "x__check_lengths__mutmut_5",
            "x__check_lengths__mutmut_6",
            *(
                f"x__checked_transitions__mutmut_{i}"
                for i in (9, 10, 11, 20, 22, 24, 25, 26, 28, 29)
            ),
            *(f"x__checked_stage__mutmut_{i}" for i in (16, 17, 18, 19, 32, 33, 34)),
            "x__checked_terminal__mutmut_14",
            "x__checked_terminal__mutmut_15",
        )
    },
    "agents.planning.dp.x_box_offsets__mutmut_17": RESHAPE,
    "agents.planning.dp.x__expect__mutmut_12": (
        "equivalent: 1.0 instead of 0.0 at a dead end meets a zero probability (1.0 * 0 = 0) "
        "or a positive one (then overwritten with the worst value)"
    ),
    "agents.planning.dp.x__expect__mutmut_14": "equivalent: astype(None) is astype(float64)",
    "agents.planning.dp.x__expect__mutmut_15": "equivalent: astype(None) is astype(float64)",
    **{
        f"agents.planning.dp.xǁDPSolutionǁ_index__mutmut_{i}": ZIP for i in (20, 23, 24, 37, 40, 41)
    },
    **{
        f"agents.planning.dp.xǁDPSolutionǁq_values__mutmut_{i}": (
            "equivalent: the value put in the rows of infeasible actions before the expectation; "
            "their Q values are overwritten with the worst value"
        )
        for i in (25, 27)
    },
    **{
        f"agents.planning.dp.{name}": DTYPE
        for name in (
            "x__checked_transitions__mutmut_3",
            "x__checked_transitions__mutmut_5",
            "x__checked_stage__mutmut_11",
            "x__checked_stage__mutmut_13",
            "x__checked_terminal__mutmut_5",
            "x__checked_terminal__mutmut_7",
        )
    },
    **{f"agents.planning.dp.x__backward_induction__mutmut_{i}": NAN_IGNORED for i in (1, 37, 41)},
    **{
        f"agents.planning.dp.x__backward_induction__mutmut_{i}": (
            "equivalent: the initial placeholder of each step's policy, overwritten at every step"
        )
        for i in (11, 13, 14)
    },
    **{
        f"agents.planning.dp.x__backward_induction__mutmut_{i}": (
            "equivalent: the value put at infeasible points of g before the expectation; their "
            "rows are overwritten with the worst value"
        )
        for i in (31, 33)
    },
    # bot_env/sim/core.py
    **{
        f"bot_env.sim.core.xǁSimulatorǁ{name}": ROWS
        for name in (
            "carrier_velocity__mutmut_4",
            "carrier_velocity__mutmut_6",
            "belief__mutmut_3",
            "belief__mutmut_5",
            "observation__mutmut_4",
            "observation__mutmut_6",
            "decision_keys__mutmut_4",
            "decision_keys__mutmut_6",
            "_advance__mutmut_4",
            "_advance__mutmut_6",
            "_update_masks__mutmut_4",
            "_update_masks__mutmut_6",
        )
    },
    "bot_env.sim.core.xǁSimulatorǁcarrier_velocity__mutmut_20": (
        "equivalent: the course's first step passed as (x, y, z) instead of (x, y); the kernel "
        "reads its x and y only"
    ),
    **{
        f"bot_env.sim.core.xǁSimulatorǁobservation__mutmut_{i}": (
            "equivalent: the `True in bad` shortcut before flatnonzero changed; an observation "
            "always has an unclipped column (each target's 0/1 flag), so the list is the same"
        )
        for i in (68, 70)
    },
    "bot_env.sim.core.xǁSimulatorǁ_update_masks__mutmut_16": (
        "equivalent: None written into a bool array is False"
    ),
    "bot_env.sim.core.xǁSimulatorǁ_update_tma__mutmut_59": RESHAPE,
    "bot_env.sim.core.xǁSimulatorǁ_update_tma__mutmut_68": RESHAPE,
    "bot_env.sim.core.xǁSimulatorǁ_update_tma__mutmut_74": (
        "equivalent: tracks step at t > 0 -> t >= 0; no track exists at time 0 (reset forgets "
        "them before observing time 0; a branch is first observed at t0 + 1)"
    ),
    **{
        f"bot_env.sim.core.xǁSimulatorǁ_start_tracks__mutmut_{i}": (
            "equivalent: dtype=float dropped; FilterBank.start_from converts the estimate to float"
        )
        for i in (25, 27, 30, 32)
    },
    **{
        f"bot_env.sim.core.xǁSimulatorǁ__init____mutmut_{i}": DTYPE
        for i in (66, 68, 71, 73, 79, 81)
    },
    "bot_env.sim.core.xǁSimulatorǁ__init____mutmut_55": (
        "equivalent: one more entry of the headings' sines and cosines (time index "
        "total_steps + 1), never read"
    ),
    **{
        f"bot_env.sim.core.xǁSimulatorǁ__init____mutmut_{i}": (
            "equivalent: dtype=np.int64 dropped; np.full of a Python int is int64"
        )
        for i in (93, 96)
    },
    **{
        f"bot_env.sim.core.xǁSimulatorǁ__init____mutmut_{i}": (
            "equivalent: the prefix's mask of all moves as float ones; the kernel reads it as truth"
        )
        for i in (99, 101)
    },
    "bot_env.sim.core.xǁSimulatorǁ_observe__mutmut_95": (
        "equivalent: counter-detection at SE > 0 -> SE >= 0 differs at exactly 0.0 dB only"
    ),
    # bot_env/sim/features.py
    "bot_env.sim.features.xǁPlannerFeaturesǁ__init____mutmut_12": (
        "equivalent: the codec name 'UTF-8' for 'utf-8'"
    ),
    "bot_env.sim.features.xǁPlannerFeaturesǁ__init____mutmut_37": (
        "equivalent: one more (never filled, never read) row of prior covariances; times are "
        "clipped to total_steps"
    ),
    **{f"bot_env.sim.features.xǁPlannerFeaturesǁ__init____mutmut_{i}": ZIP for i in (43, 46, 47)},
    **{
        f"bot_env.sim.features.xǁPlannerFeaturesǁ__init____mutmut_{i}": DTYPE
        for i in (50, 52, 55, 57, 67, 69)
    },
    "bot_env.sim.features.xǁPlannerFeaturesǁapplied_actions__mutmut_21": (
        "equivalent: the nearest allowed move taken for allowed moves too; it is the move itself "
        "(distance 0)"
    ),
    **{
        f"bot_env.sim.features.xǁPlannerFeaturesǁ{name}": (
            "equivalent: dtype=np.int64 dropped from the time indices; they are integers already"
        )
        for name in (
            "next_xy__mutmut_7",
            "next_xy__mutmut_9",
            "expected_costs__mutmut_3",
            "expected_costs__mutmut_5",
        )
    },
    **{
        f"bot_env.sim.features.xǁPlannerFeaturesǁ{name}": DTYPE
        for name in (
            "next_xy__mutmut_26",
            "next_xy__mutmut_28",
            "next_xy__mutmut_30",
            "next_xy__mutmut_32",
            "expected_costs__mutmut_26",
            "expected_costs__mutmut_28",
        )
    },
    "bot_env.sim.features.xǁPlannerFeaturesǁexpected_costs__mutmut_29": (
        "equivalent: the generic path taken with packed fields; World.pair_costs then calls the "
        "same packed kernel on the same sums, so the costs are the same bit for bit"
    ),
    **{
        f"bot_env.sim.features.xǁPlannerFeaturesǁexpected_costs__mutmut_{i}": (
            "equivalent: dtype=bool dropped; the masks are bool arrays already"
        )
        for i in (55, 57)
    },
    "bot_env.sim.features.xǁPlannerFeaturesǁexpected_costs__mutmut_63": (
        "equivalent: take_along_axis without axis=1 takes the last axis, the same for 2-D"
    ),
    **{
        f"bot_env.sim.features.x_check_observation_features__mutmut_{i}": (
            "equivalent: the separator of the allowed values; there is one value, so it never "
            "appears"
        )
        for i in (11, 12)
    },
    # bot_env/sim/branches.py, state.py, observation.py
    "bot_env.sim.branches.x_prefix_positions__mutmut_15": (
        "equivalent: + zero -> - zero; x - 0.0 == x + 0.0 (a signed zero aside, equal)"
    ),
    **{f"bot_env.sim.state.xǁTargetLawsǁfrom_targets__mutmut_{i}": DTYPE for i in (4, 6, 19, 21)},
    "bot_env.sim.observation.x_observation_space__mutmut_24": (
        "equivalent: dtype=np.float32 dropped from Box; its default dtype is float32"
    ),
    **{
        f"bot_env.sim.observation.x_observation_space__mutmut_{i}": (
            "equivalent: a bound left float64; Box casts it to its float32 dtype, and every "
            "bound is exact in float32"
        )
        for i in (25, 26)
    },
    # the njit kernels of bot_env/sim (scripts/mutate_kernels.py, numba's JIT off)
    **{
        f"bot_env.sim.kernels.x_advance_rows__mutmut_{i}": (
            "equivalent: the initial 'best' of the nearest-move search; every row has an allowed "
            "move (the holding fallback), which overwrites it"
        )
        for i in (13, 14)
    },
    "bot_env.sim.kernels.x_mask_rows__mutmut_13": (
        "equivalent: anything = None instead of False; `None or ok` is ok"
    ),
    "bot_env.sim.kernels.x_losses_rows__mutmut_6": UNUSED,
    "bot_env.sim.kernels.x_losses_rows__mutmut_9": UNUSED,
    "bot_env.sim.features.x_psd_cholesky__mutmut_2": (
        "equivalent: cov.shape[1] for shape[0] of a square matrix"
    ),
    "bot_env.sim.features.x_next_target_xy__mutmut_11": UNUSED,
    "bot_env.sim.features.x_mean_costs_kernel__mutmut_8": UNUSED,
    "bot_env.sim.observation.x_observation_rows__mutmut_56": "equivalent: col - 0 is col + 0",
}


def read_results(mutants: Path) -> dict[str, dict[str, int | None]]:
    """Exit code of every mutant, per mutated source file (path relative to ``mutants``)."""
    out: dict[str, dict[str, int | None]] = {}
    for meta in sorted(mutants.rglob("*.py.meta")):
        codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        out[str(meta.relative_to(mutants))[: -len(".meta")]] = codes
    return out


def score_table(results: dict[str, dict[str, int | None]]) -> tuple[list[list[object]], list[str]]:
    """Rows (module, mutants, equivalent, message-only, killed, survived, not run, score %).

    The score is killed / (mutants - equivalent - message-only); the second value returned
    lists the problems with ``EXCLUDED`` (a listed mutant killed, or no longer generated).
    """
    rows: list[list[object]] = []
    problems: list[str] = []
    seen: set[str] = set()
    totals = [0] * 6
    for module, codes in results.items():
        counts = [
            len(codes),
            0,
            0,
            0,
            0,
            0,
        ]  # mutants, equivalent, message, killed, survived, other
        for name, code in codes.items():
            if name in EXCLUDED:
                seen.add(name)
                counts[2 if EXCLUDED[name].startswith("message-only") else 1] += 1
                if code in KILLED:
                    problems.append(f"{name}: listed as excluded but killed")
            elif code in KILLED:
                counts[3] += 1
            elif code in SURVIVED:
                counts[4] += 1
            else:
                counts[5] += 1  # not checked, no tests, timeout: counted as not killed
        rows.append([module, *counts, _score(counts)])
        totals = [a + b for a, b in zip(totals, counts, strict=True)]
    rows.append(["all", *totals, _score(totals)])
    problems += [f"{name}: listed as excluded but not generated" for name in EXCLUDED.keys() - seen]
    return rows, problems


def _score(counts: list[int]) -> str:
    counted = counts[0] - counts[1] - counts[2]
    return f"{100.0 * counts[3] / counted:.1f}" if counted else "-"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutants", type=Path, default=Path("mutants"))
    parser.add_argument("--list", action="store_true", help="the excluded mutants (Markdown)")
    args = parser.parse_args(argv)
    if args.list:
        for name, why in EXCLUDED.items():
            print(f"* `{name}`: {why}")
        return 0
    results = read_results(args.mutants)
    if not results:
        print(f"no mutmut results under {args.mutants}/: run `mutmut run` first", file=sys.stderr)
        return 1
    rows, problems = score_table(results)
    head = ["module", "mutants", "equivalent", "message-only", "killed", "survived", "not run"]
    head.append("score %")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for row in rows:
        print("| " + " | ".join(str(v) for v in row) + " |")
    for p in problems:
        print("warning:", p, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
