"""The report's claims on a partial sweep: cells still missing seeds are never compared."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mofql.experiments.report import claims, planned_counts
from mofql.experiments.results import RunResult

Key = tuple[float, float, int, int]


def run(gamma: float, tau: float, H: int, seed: int) -> RunResult:
    config = {"gamma": gamma, "tau": tau, "H": H, "K_max": 30, "epochs": 10}
    returns = np.array([[1.0, 0.0], [0.0, 1.0]])
    return RunResult(f"g{gamma}_t{tau}_H{H}_s{seed}", Path("."), config, seed, returns)


def plan_of(cells: dict[Key, int]) -> dict[str, Any]:
    specs = []
    for (g, t, h, k), n in cells.items():
        for s in range(n):
            config = {"gamma": g, "tau": t, "H": h, "K_max": k}
            specs.append({"run": f"g{g}_t{t}_H{h}_s{s}", "seed_index": s, "config": config})
    return {"runs": specs}


def line(lines: list[str], claim: str) -> str:
    (found,) = [x for x in lines if claim in x]
    return found


# Three temperatures at gamma = 0.5, H = 9, two seeds each; tau = 2 has the best mean HV.
COMPLETE: dict[Key, list[float]] = {
    (0.5, 1.0, 9, 30): [1.0, 1.0],
    (0.5, 2.0, 9, 30): [3.0, 3.0],
    (0.5, 3.0, 9, 30): [2.0, 2.0],
    (0.5, 2.0, 7, 30): [3.03, 3.03],
}
PLANNED = {k: 2 for k in COMPLETE} | {(0.5, 2.0, 5, 30): 2}


def runs_of(hv: dict[Key, list[float]]) -> list[RunResult]:
    return [run(g, t, h, s) for (g, t, h, _), v in hv.items() for s in range(len(v))]


def test_planned_counts_counts_seeds_per_cell() -> None:
    assert planned_counts(plan_of(PLANNED)) == PLANNED


def test_complete_cells_are_compared() -> None:
    hv = dict(COMPLETE)
    out = claims(runs_of(hv), hv, {k: 2 for k in COMPLETE})
    best = line(out, "tau = 2 gives the best HV")
    assert "holds; tau = 2 is best in 1 of 1" in best and "Left out" not in best
    h = line(out, "H barely matters")
    assert "median 1.0 %" in h and "over 1 (gamma, tau) cells" in h and "Left out" not in h


def test_a_cell_missing_seeds_is_left_out_and_said_so() -> None:
    # tau = 3 has one of its two seeds in, with an HV that would make it the best temperature.
    hv = dict(COMPLETE) | {(0.5, 3.0, 9, 30): [5.0], (0.5, 2.0, 5, 30): [9.0]}
    out = claims(runs_of(hv), hv, PLANNED)
    best = line(out, "tau = 2 gives the best HV")
    assert "not enough runs to tell" in best
    assert "Left out until all their runs are in: 2 (gamma, H) cases." in best
    # Without the plan every cell present counts as complete, and tau = 3 would win.
    assert "Best tau: (gamma 0.5, H 9): 3." in line(claims(runs_of(hv), hv), "tau = 2 gives")
    # H = 5 has one seed of two: only H = 9 and H = 7 are compared (1 % apart, not 100 %+).
    h = line(out, "H barely matters")
    assert "median 1.0 %" in h
    assert "Left out until all their runs are in: 2 (gamma, tau, H) cells." in h


def test_a_cell_with_no_runs_yet_counts_as_unfinished() -> None:
    hv = {k: v for k, v in COMPLETE.items() if k[1] != 3.0}
    out = claims(runs_of(hv), hv, PLANNED)
    assert "2 (gamma, H) cases" in line(out, "tau = 2 gives the best HV")
    assert "not testable yet" not in line(out, "H barely matters")


def test_a_claim_that_holds_in_few_cases_does_not_hold() -> None:
    # Four (gamma, H) cases of three temperatures; tau = 2 is best in 0 to 4 of them.
    def cases(wins: int) -> dict[Key, list[float]]:
        hv: dict[Key, list[float]] = {}
        for i, g in enumerate((0.2, 0.4, 0.6, 0.8)):
            top = 2.0 if i < wins else 3.0
            for t in (1.0, 2.0, 3.0):
                hv[(g, t, 9, 30)] = [2.0 if t == top else 1.0]
        return hv

    verdicts = {}
    for wins in (0, 1, 2, 3, 4):
        hv = cases(wins)
        best = line(claims(runs_of(hv), hv), "tau = 2 gives the best HV")
        assert f"tau = 2 is best in {wins} of 4" in best
        verdicts[wins] = best.split("**: ")[1].split(";")[0]
    assert verdicts == {
        0: "does not hold",
        1: "does not hold",
        2: "does not hold",
        3: "mostly holds",
        4: "holds",
    }
