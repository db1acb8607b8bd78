"""The README's figure: a run's front and trajectories side by side, from its own PNGs.

    python tools/readme_figure.py RUN_DIR docs/figures/default-run.png

RUN_DIR is a `mofql train` folder on the reach-avoid game (its front.png and trajectories.png);
the README's figure is the default run's (`mofql train --out runs/default`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a mofql train folder on the reach-avoid game")
    parser.add_argument("out", type=Path, help="the PNG to write")
    args = parser.parse_args(argv)
    panels = [args.run / "front.png", args.run / "trajectories.png"]
    missing = [str(p) for p in panels if not p.is_file()]
    if missing:
        parser.error(f"missing {', '.join(missing)} (train with plots, on the game)")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    images = [plt.imread(p) for p in panels]
    widths = [image.shape[1] for image in images]
    height = max(image.shape[0] for image in images)
    fig, axes = plt.subplots(
        1, 2, figsize=(sum(widths) / 120, height / 120), gridspec_kw={"width_ratios": widths}
    )
    for ax, image in zip(axes, images, strict=True):
        ax.imshow(image)
        ax.set_axis_off()
    fig.subplots_adjust(left=0, right=1, top=1, bottom=0, wspace=0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
