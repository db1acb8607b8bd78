"""Draw the reach-avoid field as an RGB array with numpy alone (for ``render()``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray


class Field(Protocol):
    """What is drawn of the game (a :class:`~mofql.envs.reach_avoid.ReachAvoidEnv`)."""

    field_size: float
    target: tuple[float, float]
    pit: tuple[float, float]
    capture_radius: float
    pit_radius: float | None


# Distinct path colours (RGB), cycled.
PATH_COLOURS = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
    ],
    dtype=np.uint8,
)
TARGET_COLOUR = np.array([46, 139, 87], dtype=np.uint8)
PIT_COLOUR = np.array([178, 34, 34], dtype=np.uint8)


def draw_field(
    env: Field, paths: Sequence[NDArray[np.float64]], size: int = 400
) -> NDArray[np.uint8]:
    """The field with target, pit and the given paths, as an array of shape (size, size, 3).

    The image's y axis points up (row 0 is the top of the field).
    """
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    scale = (size - 1) / env.field_size
    rows, cols = np.mgrid[0:size, 0:size]
    fx = cols / scale
    fy = (size - 1 - rows) / scale

    def disk(centre: tuple[float, float], radius: float, colour: NDArray[np.uint8]) -> None:
        inside = (fx - centre[0]) ** 2 + (fy - centre[1]) ** 2 <= radius**2
        image[inside] = colour

    disk(env.target, env.capture_radius, TARGET_COLOUR)
    disk(env.pit, env.pit_radius if env.pit_radius is not None else 1.5, PIT_COLOUR)
    image[[0, -1], :] = 0
    image[:, [0, -1]] = 0

    for k, path in enumerate(paths):
        pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0:
            continue
        colour = PATH_COLOURS[k % len(PATH_COLOURS)]
        # Sample every segment at about two points per pixel, then mark a 2x2 pen.
        seg = np.diff(pts, axis=0)
        n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) * scale * 2)).astype(int)
        samples = [pts[:1]] + [
            pts[i] + np.linspace(0.0, 1.0, n[i] + 1)[1:, None] * seg[i] for i in range(len(seg))
        ]
        xy = np.vstack(samples)
        c = np.clip(np.round(xy[:, 0] * scale).astype(int), 0, size - 1)
        r = np.clip(np.round(size - 1 - xy[:, 1] * scale).astype(int), 0, size - 1)
        for dr in (0, 1):
            for dc in (0, 1):
                image[np.clip(r + dr, 0, size - 1), np.clip(c + dc, 0, size - 1)] = colour
    return image
