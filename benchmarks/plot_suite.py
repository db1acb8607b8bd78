"""The suite benchmark's figure: per environment, each method's HV as a share of the known
front's, and its training speed, from the ``--out`` files of ``bench_suite.py``.

    python benchmarks/plot_suite.py FILE.json [FILE.json ...] [--envs ROW,...] --out PNG

Rows of later files replace those of earlier ones (the same env and method); ``--envs``
keeps only the rows named (a file's rows run at another budget can be left out). The HV panel
shows the environments with a known front (Deep Sea Treasure, fruit-tree, resource-gathering),
scored as ``bench_suite.py --summary`` scores them; the speed panel shows every environment
with a rate. A failed method is left out of its environment's bars.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from bench_suite import METHODS, SUITE, read_rows, scored_truth


def max_rate(rates: dict[str, dict[str, float]]) -> float:
    """The largest rate of any method on any environment (1 if there is none)."""
    return max((v for methods in rates.values() for v in methods.values()), default=1.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path, help="--out files of bench_suite.py")
    parser.add_argument("--envs", default=None, help="comma-separated rows to draw (all)")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    rows = read_rows(args.files)
    unknown = [name for name in rows if name not in SUITE]
    if unknown:
        parser.error(f"rows of no suite env: {', '.join(unknown)}")
    if args.envs is not None:
        chosen = [name.strip() for name in args.envs.split(",") if name.strip()]
        missing = [name for name in chosen if name not in rows]
        if missing:
            parser.error(f"no rows for {', '.join(missing)} in the files given")
        rows = {name: rows[name] for name in chosen}

    ratios: dict[str, dict[str, float]] = {}
    for name, methods in rows.items():
        _, true_hv = scored_truth(name)
        if true_hv:
            ratios[name] = {
                m: 100 * float(np.mean(r["hv"])) / true_hv for m, r in methods.items() if r["hv"]
            }
    rates = {
        name: {m: float(np.mean(r["rate"])) for m, r in methods.items() if r["rate"]}
        for name, methods in rows.items()
    }

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 2, figsize=(13, 0.42 * max(len(rates), len(ratios)) + 1.6))
    width = 0.8 / len(METHODS)
    for ax, data, label in (
        (axes[0], ratios, "HV, % of the known front's"),
        (axes[1], rates, "training env steps/s (log scale)"),
    ):
        names = list(data)
        y = np.arange(len(names))
        for k, method in enumerate(METHODS):
            values = [data[n].get(method, np.nan) for n in names]
            ax.barh(y + (k - (len(METHODS) - 1) / 2) * width, values, width, label=method)
        ax.set_yticks(y, names, fontsize="small")
        ax.invert_yaxis()
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3)
    axes[1].set_xscale("log")
    ticks = [v for v in (1e2, 3e2, 1e3, 3e3, 1e4, 3e4, 1e5, 3e5) if v <= 2 * max_rate(rates)]
    axes[1].xaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
    axes[1].xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:,.0f}"))
    axes[1].xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(METHODS), fontsize="small")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
