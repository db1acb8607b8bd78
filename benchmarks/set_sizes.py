"""How large the sets of a trained run are where the agent goes: a run folder's Q-table read.

The cost of the whole-front targets on a fuzzy table grows with the size of each fired rule's
G*_l (the non-dominated union of its actions' sets, (20)): every sum of the targets takes
K_max x |G*_l| points through the non-dominated filter. This prints, for each run folder given,
the mean set size and the mean |G*_l|, both weighted by how often each rule was updated (the
visit counts of the ``visits`` step size; a run on another schedule has none and is refused).

    python benchmarks/set_sizes.py RUN_DIR [RUN_DIR ...] [--rules 300]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mofql.pareto import nondominated


def set_sizes(run: Path, n_rules: int) -> tuple[float, float, int]:
    """(visit-weighted mean set size, visit-weighted mean |G*_l| over the ``n_rules`` most
    visited rules, the number of rules with any visit) of the run folder ``run``."""
    with np.load(run / "model.npz", allow_pickle=False) as z:
        if "visits" not in z.files:
            raise SystemExit(f"{run}: the model has no visit counts (step size not 'visits')")
        sets = z["q_sets"]
        counts = z["counts"]
        visits = z["visits"]
    per_rule = visits.sum(axis=1)
    if not per_rule.any():
        raise SystemExit(f"{run}: no rule was ever updated")
    mean_set = float((counts * visits).sum() / visits.sum())
    top = np.argsort(-per_rule, kind="stable")[:n_rules]
    top = top[per_rule[top] > 0]
    union_sizes = np.array(
        [
            nondominated(
                np.concatenate([sets[r, a, : counts[r, a]] for a in range(sets.shape[1])])
            ).shape[0]
            for r in top
        ]
    )
    weights = per_rule[top]
    mean_union = float((union_sizes * weights).sum() / weights.sum())
    return mean_set, mean_union, int((per_rule > 0).sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders of mofql train")
    parser.add_argument("--rules", type=int, default=300, help="most visited rules read")
    args = parser.parse_args(argv)
    if args.rules < 1:
        parser.error("--rules must be at least 1")
    print("run | rules updated | mean set size | mean |G*_l|  (both weighted by visits)")
    for run in args.runs:
        mean_set, mean_union, used = set_sizes(run, args.rules)
        print(f"{run} | {used} | {mean_set:.2f} | {mean_union:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
