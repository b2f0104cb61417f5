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
