"""Archives of sweeps: the same report, a resumable copy, merging, and refusals."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from command_line import run_mofql
from mofql.experiments.archive import MODEL_FILES, archive_sweep
from mofql.experiments.report import make_report
from mofql.experiments.report_figures import model_runs
from mofql.experiments.results import load_results
from mofql.experiments.sweep import SweepError, run_sweep

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.toml"
TIMING = {"training_seconds", "steps_per_second"}

pytestmark = pytest.mark.skipif(not SMOKE.exists(), reason="needs a source checkout")


@pytest.fixture
def smoke(smoke_sweep: Path) -> Path:
    """The session's smoke sweep; tests copy it before changing it."""
    return smoke_sweep


def summary_rows(folder: Path) -> list[dict[str, str]]:
    with open(folder / "summary.csv") as fh:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(fh)]


def test_archive_keeps_what_the_report_reads_and_gives_the_same_report(
    smoke: Path, tmp_path: Path
) -> None:
    counts = archive_sweep(smoke, tmp_path / "archive")
    archive = tmp_path / "archive"
    _, runs = load_results(smoke)
    wanted = {r.name for r in model_runs(runs)}
    # Figures 9, 11 and 14 draw models: the K_max = 5 run and the first seeds of tau = 2.
    assert "K_max=5_gamma=0.8_tau=2_seed=0" in wanted
    assert "K_max=30_gamma=0.8_tau=2_seed=0" in wanted and "K_max=30_gamma=0_tau=2_seed=0" in wanted
    assert counts == {"runs": 10, "archived": 10, "kept": 0, "models": len(wanted),
                      "missing_models": 0}  # fmt: skip
    for r in runs:
        folder = archive / "runs" / r.name
        for name in ("config.json", "result.json", "summary.json", "front.csv"):
            assert (folder / name).read_bytes() == (r.folder / name).read_bytes()
        for name in MODEL_FILES:
            assert (folder / name).is_file() == (r.name in wanted)
        with open(folder / "history.csv") as fh:
            kept = list(csv.DictReader(fh))
        with open(r.folder / "history.csv") as fh:
            full = list(csv.DictReader(fh))
        assert kept == [row for row in full if row["hypervolume"]] and len(kept) < len(full)
    assert summary_rows(archive) == summary_rows(smoke)
    assert not list(archive.rglob("*.tmp"))

    # The report of the archive is the report of the full folder, figures included.
    a = make_report(smoke, tmp_path / "from-sweep")
    b = make_report(archive, tmp_path / "from-archive")
    assert a.read_text() == b.read_text()
    assert "model not kept" not in b.read_text()
    for k in range(9, 15):
        assert (b.parent / "figures" / f"figure_{k:02d}.png").stat().st_size > 5000
    assert not (archive / "report.md").exists()  # --out leaves the archive alone


def test_a_copy_of_an_archive_resumes_the_sweep(smoke: Path, tmp_path: Path) -> None:
    # Archive a sweep that finished only part of the plan, then resume from a copy.
    partial = tmp_path / "partial"
    shutil.copytree(smoke, partial)
    missing = ["K_max=30_gamma=0_tau=0_seed=1", "K_max=5_gamma=0.8_tau=2_seed=0"]
    for name in missing:
        shutil.rmtree(partial / "runs" / name)
    assert archive_sweep(partial, tmp_path / "archive")["archived"] == 8
    resumed = tmp_path / "resumed"
    shutil.copytree(tmp_path / "archive", resumed)
    counts = run_sweep(SMOKE, resumed, workers=1)
    assert counts == {"runs": 10, "already_done": 8, "done": 2, "failed": 0,
                      "seconds": counts["seconds"]}  # fmt: skip
    assert summary_rows(resumed) == summary_rows(smoke)
    # Archiving the resumed folder into the archive merges the two new runs in, and the
    # K_max = 5 run's model, which Figure 11 draws, is now kept.
    again = archive_sweep(resumed, tmp_path / "archive")
    assert again["archived"] == 10 and again["missing_models"] == 0
    assert (tmp_path / "archive" / "runs" / missing[1] / "model.npz").is_file()
    assert summary_rows(tmp_path / "archive") == summary_rows(smoke)


def test_archiving_into_an_archive_keeps_runs_the_source_lacks(smoke: Path, tmp_path: Path) -> None:
    archive = tmp_path / "archive"
    archive_sweep(smoke, archive)
    before = {p.relative_to(archive): p.read_bytes() for p in archive.rglob("*") if p.is_file()}
    fresh = tmp_path / "fresh"
    shutil.copytree(smoke, fresh)
    for name in [p.name for p in (fresh / "runs").iterdir()][:6]:
        shutil.rmtree(fresh / "runs" / name)
    counts = archive_sweep(fresh, archive)
    assert counts["archived"] == 4 and counts["kept"] == 6
    after = {p.relative_to(archive): p.read_bytes() for p in archive.rglob("*") if p.is_file()}
    assert after == before  # the same results, nothing lost


def test_a_missing_model_leaves_an_explained_gap_in_the_figures(
    smoke: Path, tmp_path: Path
) -> None:
    archive = tmp_path / "archive"
    archive_sweep(smoke, archive)
    for p in archive.glob("runs/*/model.*"):
        p.unlink()
    text = make_report(archive, tmp_path / "report").read_text()
    assert "(the model of K_max=30_gamma=0.8_tau=2_seed=0 was not kept)" in text
    counts = archive_sweep(smoke, archive)  # archiving again brings the models back
    assert counts["missing_models"] == 0 and counts["models"] >= 3


def test_bad_archive_folders_are_refused(smoke: Path, tmp_path: Path) -> None:
    with pytest.raises(SweepError, match="not a sweep folder"):
        archive_sweep(tmp_path, tmp_path / "a")
    with pytest.raises(SweepError, match="must not lie inside each other"):
        archive_sweep(smoke, smoke / "archive")
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match="not empty and holds no sweep"):
        archive_sweep(smoke, other)
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "plan.json").write_text(json.dumps({"digest": "0123", "runs": []}))
    with pytest.raises(SweepError, match="archive of a different sweep"):
        archive_sweep(smoke, foreign)


def test_cli_archive_and_report_out(smoke: Path, tmp_path: Path) -> None:
    proc = run_mofql("archive", str(smoke), "--out", str(tmp_path / "a"))
    assert proc.returncode == 0, proc.stderr
    assert "10 of 10 runs (10 from" in proc.stdout
    proc = run_mofql("report", str(tmp_path / "a"), "--out", str(tmp_path / "r"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "r" / "report.md").is_file()
    proc = run_mofql("archive", str(tmp_path), "--out", str(tmp_path / "b"))
    assert proc.returncode == 2 and "no plan.json" in proc.stderr
    assert "Traceback" not in proc.stderr


COMMITTED = ROOT / "docs" / "reproduction"


@pytest.mark.skipif(
    not (COMMITTED / "results" / "plan.json").exists(), reason="no committed archive"
)
def test_the_committed_report_is_made_from_the_committed_archive(tmp_path: Path) -> None:
    """docs/reproduction/report.md is exactly what `mofql report` makes of the archive beside it,
    and that archive is of the paper's sweep file."""
    from mofql.experiments.sweep import load_sweep

    plan = json.loads((COMMITTED / "results" / "plan.json").read_text())
    assert plan["digest"] == load_sweep(ROOT / "configs" / "paper.toml")["digest"]
    made = make_report(COMMITTED / "results", tmp_path)
    assert made.read_text() == (COMMITTED / "report.md").read_text()
    assert counts_in_notes() == len(load_results(COMMITTED / "results")[1])


def counts_in_notes() -> int:
    """The number of finished runs that NOTES.md says the archive holds."""
    import re

    found = re.search(r"(\d+) of 484 runs", (COMMITTED / "NOTES.md").read_text())
    assert found, "NOTES.md states how many of the 484 runs are in"
    return int(found.group(1))
