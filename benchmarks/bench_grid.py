"""How long the paper's grid takes here: a sample of its runs through the process pool and a
Dask LocalCluster, projected to all 484 runs.

    python benchmarks/bench_grid.py                     # 2 workers, 16 cells, 1 seed each
    python benchmarks/bench_grid.py --seeds 2 --workers 2

The sample is 16 cells of ``configs/paper.toml``, every H (the cost of a run grows with H) at
gamma 0.2 and 0.8 and tau 2 and 8, ``--seeds`` seeds each, 2000 epochs: the same sweep file
run twice, once with ``mofql sweep --workers N`` (local processes) and once with
``--scheduler`` pointed at a Dask LocalCluster of N single-threaded worker processes started
here. Both start with the numba
cache warm (a first, discarded run of one epoch compiles it), so the figures are the runs'.
The projection divides the grid's env steps (summed from the archived results in
docs/reproduction/results; today's code makes runs of the same distribution, steps included,
though no longer the same runs: docs/reproduction/NOTES.md) by the sample's env steps per wall
second. Dask's extra (``pip install '.[dask]'``) is needed for the second
half. Nothing here asserts a time: it prints.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHIVE = ROOT / "docs" / "reproduction" / "results" / "summary.csv"
SAMPLE = """[sweep]
seeds = {seeds}
root_seed = 2022
eval_every = 50

[base]
epochs = {epochs}
K_max = 30

[grid]
H = [9, 7, 5, 3]
gamma = [0.2, 0.8]
tau = [2.0, 8.0]
"""


def sweep(toml: Path, out: Path, extra: list[str]) -> float:
    """Wall seconds of ``mofql sweep`` on ``toml`` into ``out``."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mofql", "sweep", str(toml), "--out", str(out),
                    "--quiet", *extra], check=True)  # fmt: skip
    return time.perf_counter() - started


def sample_steps(out: Path) -> int:
    with open(out / "summary.csv", newline="") as f:
        return sum(int(row["env_steps"]) for row in csv.DictReader(f))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=1, help="seeds per cell of the sample (1)")
    parser.add_argument("--workers", type=int, default=2, help="pool processes / Dask workers")
    args = parser.parse_args()
    with open(ARCHIVE, newline="") as f:
        grid = list(csv.DictReader(f))
    grid_steps = sum(int(row["env_steps"]) for row in grid)
    print(f"the grid: {len(grid)} runs, {grid_steps:,} env steps (docs/reproduction/results)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        warm = folder / "warm.toml"
        warm.write_text(SAMPLE.format(seeds=1, epochs=1))
        sweep(warm, folder / "warm", ["--workers", "1"])  # compiles (or loads) the kernels
        toml = folder / "sample.toml"
        toml.write_text(SAMPLE.format(seeds=args.seeds, epochs=2000))
        figures = {}
        seconds = sweep(toml, folder / "pool", ["--workers", str(args.workers)])
        figures["process pool"] = (seconds, sample_steps(folder / "pool"))
        try:
            from distributed import LocalCluster
        except ImportError:
            print("Dask is not installed (pip install '.[dask]'): the pool only")
        else:
            with LocalCluster(n_workers=args.workers, threads_per_worker=1,
                              dashboard_address=None) as cluster:  # fmt: skip
                seconds = sweep(toml, folder / "dask", ["--scheduler", cluster.scheduler_address])
            figures["Dask LocalCluster"] = (seconds, sample_steps(folder / "dask"))
    runs = 16 * args.seeds
    print(f"sample: {runs} runs (H = 9, 7, 5, 3 x gamma 0.2, 0.8 x tau 2, 8; {args.seeds} "
          f"seed(s) each), {args.workers} workers\n")  # fmt: skip
    print(
        "| executor | sample wall (s) | sample env steps | env steps/s (all workers) "
        "| the grid, projected |"
    )
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, (seconds, steps) in figures.items():
        rate = steps / seconds
        hours = grid_steps / rate / 3600
        print(f"| {name} | {seconds:.1f} | {steps:,} | {rate:,.0f} | {hours:.2f} h |")


if __name__ == "__main__":
    main()
