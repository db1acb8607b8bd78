"""``mofql report``: a finished (or partial) sweep turned into the paper's tables and figures.

Writes ``DIR/report.md`` and ``DIR/figures/*.png``: Table 2 (hypervolume of the global policy,
H = 9) and Table 3 (training seconds) beside the paper's printed values, Figures 9 to 14, and a
section that tests each of the paper's claims on these results. Cells whose runs are missing are
marked; nothing is adjusted to match the paper.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mofql.experiments import paper_values as paper
from mofql.experiments.results import (
    RunResult,
    cell_key,
    close,
    common_reference,
    load_results,
    run_hypervolume,
    strictly_dominated,
)
from mofql.files import atomic_write_text

MISSING = "—"


def _cells(
    runs: list[RunResult], value: Callable[[RunResult], float]
) -> dict[tuple[Any, ...], list[float]]:
    out: dict[tuple[Any, ...], list[float]] = defaultdict(list)
    for r in runs:
        out[r.key].append(value(r))
    return out


def _mean_sd(values: list[float] | None, digits: int = 4) -> str:
    if not values:
        return MISSING
    v = np.array(values)
    sd = float(v.std(ddof=1)) if len(v) > 1 else 0.0
    return f"{v.mean():.{digits}f} ± {sd:.{digits}f} ({len(v)})"


def _lookup(cells: dict[tuple[Any, ...], list[float]], gamma: float, tau: float, H: int,
            K_max: int = 30) -> list[float] | None:  # fmt: skip
    for (g, t, h, k), v in cells.items():
        if close(g, gamma) and close(t, tau) and h == H and k == K_max:
            return v
    return None


def table_2(cells: dict[tuple[Any, ...], list[float]]) -> list[str]:
    lines = [
        "| gamma | " + " | ".join(f"tau = {t:g}: mofql | paper" for t in paper.TABLE_2_TAUS) + " |"
    ]
    lines.append("| --- |" + " --- | --- |" * len(paper.TABLE_2_TAUS))
    for gamma, printed in paper.TABLE_2.items():
        row = [f"{gamma:g}"]
        for tau, value in zip(paper.TABLE_2_TAUS, printed, strict=True):
            row += [_mean_sd(_lookup(cells, gamma, tau, 9)), f"{value:.4f}"]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def table_3(seconds: dict[tuple[Any, ...], list[float]]) -> list[str]:
    lines = []
    for H, block in paper.TABLE_3.items():
        lines.append(
            f"\n**H = {H}** (mofql seconds, mean ± standard deviation over seeds (count) / the "
            "paper's MATLAB seconds)\n"
        )
        lines.append("| gamma | " + " | ".join(f"tau = {t:g}" for t in paper.TABLE_3_TAUS) + " |")
        lines.append("| --- |" + " --- |" * len(paper.TABLE_3_TAUS))
        for gamma, printed in block.items():
            row = [f"{gamma:g}"]
            for tau, value in zip(paper.TABLE_3_TAUS, printed, strict=True):
                row.append(f"{_mean_sd(_lookup(seconds, gamma, tau, H), 0)} / {value}")
            lines.append("| " + " | ".join(row) + " |")
    return lines


def planned_counts(plan: dict[str, Any]) -> dict[tuple[Any, ...], int]:
    """How many runs (seeds) the sweep's plan holds for each (gamma, tau, H, K_max) cell."""
    out: dict[tuple[Any, ...], int] = defaultdict(int)
    for spec in plan["runs"]:
        out[cell_key(spec["config"])] += 1
    return dict(out)


def _complete(
    hv: dict[tuple[Any, ...], list[float]], planned: dict[tuple[Any, ...], int], key: Any
) -> bool:
    """Whether every planned run of the cell ``key`` is in."""
    return len(hv.get(key, [])) >= planned.get(key, 0)


def _complete_groups(
    hv: dict[tuple[Any, ...], list[float]],
    planned: dict[tuple[Any, ...], int],
    group: Callable[[tuple[Any, ...]], Any],
) -> tuple[set[Any], set[Any]]:
    """Split the groups of planned cells (``group`` maps a cell to its group) into those whose
    every cell has all its planned runs in, and those still missing some."""
    complete: set[Any] = set()
    partial: set[Any] = set()
    for key in planned:
        g = group(key)
        if g is None:
            continue
        if _complete(hv, planned, key):
            complete.add(g)
        else:
            partial.add(g)
    return complete - partial, partial


def _left_out(n: int, what: str) -> str:
    if not n:
        return ""
    return f" Left out until all their runs are in: {n} {what}."


def _verdict(hits: int, cases: int) -> str:
    """A claim checked case by case: all cases, more than half of them, or not."""
    if hits == cases:
        return "holds"
    return "mostly holds" if hits > cases / 2 else "does not hold"


def claims(
    runs: list[RunResult],
    hv: dict[tuple[Any, ...], list[float]],
    planned: dict[tuple[Any, ...], int] | None = None,
) -> list[str]:
    """One line per claim of the paper (its Section 5), with the numbers.

    ``planned`` is the number of runs each cell should have (``planned_counts`` of the plan).
    The claims that compare cells (2 to 4) use only comparisons whose every cell is complete,
    so that a partial sweep never reports a mean over some seeds against a mean over all, and
    say how many comparisons were left out. Without ``planned``, every cell present counts as
    complete.
    """
    out = []
    if not runs:
        return ["No finished runs: no claim can be tested."]
    if planned is None:
        planned = {k: len(v) for k, v in hv.items()}
    # 1. The extracted policies' returns are non-dominated (identical returns do not dominate).
    undominated = [~strictly_dominated(r.returns) for r in runs]
    all_on = sum(bool(u.all()) for u in undominated)
    frac = np.mean([u.mean() for u in undominated])
    verdict = "holds" if all_on == len(runs) else "does not hold in general"
    out.append(f"- **The fronts are non-dominated**: {verdict}. In {all_on} of {len(runs)} runs "
               f"every extracted policy is non-dominated; on average {100 * frac:.0f} % of a "
               "run's policies are on its front (the others are dominated by another policy of "
               "the same run).")  # fmt: skip
    mean = {k: float(np.mean(v)) for k, v in hv.items()}
    # 2. HV grows with gamma (H = 9, K_max = 30), per tau.
    taus, taus_partial = _complete_groups(
        hv, planned, lambda k: k[1] if k[2] == 9 and k[3] == 30 else None
    )
    checks = []
    for tau in sorted(taus):
        series = [
            (k[0], v) for k, v in mean.items() if close(k[1], tau) and k[2] == 9 and k[3] == 30
        ]
        series.sort()
        if len(series) >= 2:
            checks.append((tau, all(b[1] > a[1] for a, b in itertools.pairwise(series)), series))
    if checks:
        good = sum(ok for _, ok, _ in checks)
        detail = "; ".join(
            f"tau = {t:g}: " + ", ".join(f"{v:.3f}" for _, v in s) for t, _, s in checks
        )
        verdict = _verdict(good, len(checks))
        out.append(f"- **HV grows with gamma** (H = 9): {verdict}, increasing for {good} of "
                   f"{len(checks)} temperatures ({detail})."
                   + _left_out(len(taus_partial), "temperatures"))  # fmt: skip
    else:
        out.append("- **HV grows with gamma**: not enough finished H = 9 runs to tell."
                   + _left_out(len(taus_partial), "temperatures"))  # fmt: skip
    # 3. tau = 2 gives the best HV for gamma > 0.
    cases, cases_partial = _complete_groups(
        hv, planned, lambda k: (k[0], k[2]) if k[0] > 0 and k[3] == 30 else None
    )
    best = []
    for g, h in sorted(cases):
        cands = {k[1]: v for k, v in mean.items() if close(k[0], g) and k[2] == h and k[3] == 30}
        if len(cands) >= 3:  # a best temperature needs a few to choose from
            best.append((g, h, max(cands, key=lambda t: cands[t])))
    if best:
        hits = sum(close(t, 2.0) for _, _, t in best)
        detail = ", ".join(f"(gamma {g:g}, H {h}): {t:g}" for g, h, t in best)
        verdict = _verdict(hits, len(best))
        out.append(f"- **tau = 2 gives the best HV for gamma > 0**: {verdict}; tau = 2 is best in "
                   f"{hits} of {len(best)} (gamma, H) cases. Best tau: {detail}."
                   + _left_out(len(cases_partial), "(gamma, H) cases"))  # fmt: skip
    else:
        out.append(
            "- **tau = 2 gives the best HV for gamma > 0**: not enough runs to tell (a case needs"
            " at least three temperatures, each with all its runs in)."
            + _left_out(len(cases_partial), "(gamma, H) cases")
        )
    # 4. H barely matters: per (gamma, tau), across the values of H whose runs are all in.
    done = {k: v for k, v in mean.items() if _complete(hv, planned, k)}
    unfinished = sum(1 for k in planned if k[3] == 30 and not _complete(hv, planned, k))
    spreads = []
    for g, t in sorted({(k[0], k[1]) for k in done if k[3] == 30}):
        vals = [v for k, v in done.items() if close(k[0], g) and close(k[1], t) and k[3] == 30]
        if len(vals) >= 2 and np.mean(vals) > 0:
            spreads.append((max(vals) - min(vals)) / np.mean(vals))
    partial = _left_out(unfinished, "(gamma, tau, H) cells")
    if spreads:
        med = float(np.median(spreads))
        verdict = "holds" if med < 0.05 else "does not hold"
        out.append(f"- **H barely matters with five actions**: {verdict}; across H the mean HV "
                   f"varies by a median {100 * med:.1f} % (at most {100 * max(spreads):.1f} %) "
                   f"over {len(spreads)} (gamma, tau) cells.{partial}")  # fmt: skip
    else:
        out.append("- **H barely matters**: no (gamma, tau) cell has two values of H with all "
                   f"their runs in; not testable yet.{partial}")  # fmt: skip
    # 5. Convergence within half the epochs.
    conv = []
    for r in runs:
        if len(r.curve) < 2:
            continue
        epochs = sorted(r.curve)
        final = r.curve[epochs[-1]]
        half = [e for e in epochs if e < int(r.config["epochs"]) // 2]
        if half and final > 0:
            conv.append(abs(r.curve[half[-1]] - final) / final)
    if conv:
        within = sum(c <= 0.05 for c in conv)
        verdict = _verdict(within, len(conv))
        out.append(f"- **Runs converge within half the epochs**: {verdict}; in {within} of "
                   f"{len(conv)} runs the HV at mid-run is within 5 % of the final HV (median "
                   f"gap {100 * float(np.median(conv)):.1f} %).")  # fmt: skip
    else:
        out.append("- **Runs converge within half the epochs**: no convergence curves recorded.")
    return out


def make_report(sweep: str | Path, out: str | Path | None = None) -> Path:
    """Write ``report.md`` and ``figures/`` of the sweep folder ``sweep`` (or an archive of it)
    into ``out`` (default: the sweep folder itself); return the report's path."""
    from mofql.experiments import report_figures as figs

    plan, runs = load_results(sweep)
    folder = Path(sweep if out is None else out)
    figures = folder / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    total = len(plan["runs"])
    lines = [
        "# The paper reproduced",
        "",
        f"{len(runs)} of {total} runs of the sweep finished"
        + (
            f"; {total - len(runs)} are missing and their cells are marked {MISSING}."
            if len(runs) < total
            else "."
        ),
        "",
    ]
    if not runs:
        lines.append("Nothing to report yet.")
        atomic_write_text(folder / "report.md", "\n".join(lines) + "\n")
        return folder / "report.md"
    ref = common_reference(runs)
    hv = _cells(runs, lambda r: run_hypervolume(r, ref))
    seconds = _cells(runs, lambda r: r.learning_seconds)
    lines += [
        "Hypervolumes use one reference point for all runs, chosen as the paper does: the "
        "componentwise minimum over every evaluated return of every run here, minus 0.01: "
        f"**({', '.join(f'{v:.5f}' for v in ref)})** (the paper's was "
        f"({', '.join(str(v) for v in paper.PAPER_REFERENCE_POINT)})). Values are mean ± "
        "standard deviation over seeds (count in brackets). Returns are discounted with each "
        "run's gamma, so cells of different gamma are on different scales, as in the paper.",
        "",
        "## Table 2: hypervolume of the global policy, H = 9",
        "",
        *table_2(hv),
        "",
        "## Table 3: training seconds per run",
        "",
        "mofql's seconds are each run's time of learning on one core of the machine that ran it (a "
        "sweep resumed elsewhere mixes machines): its environment steps at the rate of every epoch "
        "but the first, which includes loading the kernels (compiling them, in a fresh install); "
        "the paper's are MATLAB 2019b CPU seconds.",
        *table_3(seconds),
        "",
        "## Figures",
        "",
    ]
    for name, caption in figs.draw_all(runs, ref, figures):
        lines += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    lines += ["## Claims", "", *claims(runs, hv, planned_counts(plan)), ""]
    atomic_write_text(folder / "report.md", "\n".join(lines) + "\n")
    return folder / "report.md"
