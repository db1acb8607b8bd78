"""``mofql archive``: a sweep's results, small enough to keep in a repository or send.

A sweep folder keeps everything of every run: the per-epoch history (about 270 kB for 2000
epochs) and the saved model (about 340 kB at H = 9), so the paper's grid takes some 300 MB.
``mofql report`` needs much less. An archive is a sweep folder that keeps, for every finished
run, its ``config.json``, ``result.json``, ``summary.json`` and ``front.csv``, the rows of
``history.csv`` that carry a hypervolume (every ``eval_every`` epochs and the last), and the
saved models of only the runs that the report's figures draw (Figures 9, 11 and 14); plus the
sweep's ``plan.json``, ``sweep.json`` and ``summary.csv``. For the paper's grid that is about
7 MB.

Because an archive is a sweep folder of the same plan, both commands accept it:
``mofql report ARCHIVE`` gives the same tables and figures as the full folder, and a copy of it
resumes: ``cp -r ARCHIVE OUT && mofql sweep CONFIG --out OUT`` runs only what the archive does
not hold. Archiving again into the same place merges: runs finished in the source are written
anew, runs that only the archive holds are kept. Runs that failed are not archived (a resumed
sweep runs them again).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from mofql.experiments.executors import SweepError
from mofql.experiments.sweep import finished_rows, write_summary
from mofql.files import atomic_write_bytes, atomic_write_text, read_json

MARKER = "result.json"  # written last: a run folder without it is not finished
RUN_FILES = ("config.json", "summary.json", "front.csv")
MODEL_FILES = ("model.json", "model.npz")


def evaluated_history(path: Path) -> str:
    """The rows of a run's ``history.csv`` that carry a hypervolume, as CSV text (same header)."""
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or "hypervolume" not in reader.fieldnames:
            raise SweepError(f"{path} has no hypervolume column: not a run's history")
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=reader.fieldnames, lineterminator="\n")
        writer.writeheader()
        for row in reader:
            if row["hypervolume"]:
                writer.writerow(row)
    return out.getvalue()


def _plan_of(folder: Path) -> dict[str, Any]:
    path = folder / "plan.json"
    if not path.is_file():
        raise SweepError(f"{folder} is not a sweep folder (it has no plan.json)")
    plan: dict[str, Any] = read_json(path)
    return plan


def _copy(src: Path, dst: Path) -> None:
    atomic_write_bytes(dst, src.read_bytes())


def archive_sweep(source: str | Path, dest: str | Path) -> dict[str, int]:
    """Write (or update) the archive ``dest`` of the sweep folder ``source``.

    Returns:
        Counts: ``runs`` in the plan, ``archived`` (finished in the source, written now),
        ``kept`` (finished only in the archive), ``models`` kept, ``missing_models`` (a figure's
        run whose model neither folder holds: its figure panel says so).

    Raises:
        SweepError: ``source`` is not a sweep folder, ``dest`` holds another sweep, or one of the
            two folders lies inside the other.
    """
    from mofql.experiments.report_figures import model_runs
    from mofql.experiments.results import load_results

    src, dst = Path(source), Path(dest)
    plan = _plan_of(src)
    a, b = src.resolve(), dst.resolve()
    if a == b or a in b.parents or b in a.parents:
        raise SweepError(f"the archive {dst} and the sweep {src} must not lie inside each other")
    if (dst / "plan.json").exists() and _plan_of(dst).get("digest") != plan["digest"]:
        raise SweepError(f"{dst} holds the archive of a different sweep: use another folder")

    if dst.is_dir() and any(dst.iterdir()) and not (dst / "plan.json").exists():
        raise SweepError(f"{dst} is not empty and holds no sweep: use another folder")

    done = finished_rows(src, plan)
    already = finished_rows(dst, plan) if (dst / "plan.json").exists() else {}
    _, runs = load_results(src)
    if already:
        runs += [r for r in load_results(dst)[1] if r.name not in done]
    wanted = {r.name for r in model_runs(runs)}

    dst.mkdir(parents=True, exist_ok=True)
    for name in ("plan.json", "sweep.json"):
        if (src / name).is_file():
            _copy(src / name, dst / name)
    for run in done:
        s, d = src / "runs" / run, dst / "runs" / run
        d.mkdir(parents=True, exist_ok=True)
        (d / MARKER).unlink(missing_ok=True)  # the marker goes last, as in a sweep
        for name in RUN_FILES:
            if (s / name).is_file():
                _copy(s / name, d / name)
        atomic_write_text(d / "history.csv", evaluated_history(s / "history.csv"))
        for name in MODEL_FILES:
            if run in wanted and (s / name).is_file():
                _copy(s / name, d / name)
        _copy(s / MARKER, d / MARKER)

    models = missing = 0
    for run in set(done) | set(already):
        d = dst / "runs" / run
        if run in wanted:
            have = all((d / name).is_file() for name in MODEL_FILES)
            models += have
            missing += not have
        else:
            for name in MODEL_FILES:
                (d / name).unlink(missing_ok=True)
    write_summary(dst, plan, finished_rows(dst, plan))
    return {
        "runs": len(plan["runs"]),
        "archived": len(done),
        "kept": len(set(already) - set(done)),
        "models": models,
        "missing_models": missing,
    }
