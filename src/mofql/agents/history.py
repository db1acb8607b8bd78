"""What training records per episode, and the callback it calls."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mofql._validation import FloatArray


@dataclass
class History:
    """Per-epoch training record, one entry per episode, in order.

    Attributes:
        epoch: 0-based epoch numbers.
        steps: environment steps of the episode.
        returns: undiscounted return vector of the episode (the raw vector reward summed).
        discounted_returns: its discounted return, sum_t gamma^t r_{t+1}.
        mean_q_size: mean number of Q-vectors per rule and action at the episode's end (1.0
            for the scalar FQL).
        alpha: the learning rate of the epoch.
        seconds: wall time of the episode, learning included.
    """

    epoch: list[int] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    returns: list[FloatArray] = field(default_factory=list)
    discounted_returns: list[FloatArray] = field(default_factory=list)
    mean_q_size: list[float] = field(default_factory=list)
    alpha: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.epoch)

    def row(self, i: int) -> dict[str, Any]:
        """Entry ``i`` as a flat dict (return components as return_0, return_1, ...)."""
        out: dict[str, Any] = {"epoch": self.epoch[i], "steps": self.steps[i]}
        for k, v in enumerate(self.returns[i]):
            out[f"return_{k}"] = float(v)
        for k, v in enumerate(self.discounted_returns[i]):
            out[f"discounted_return_{k}"] = float(v)
        out["mean_q_size"] = self.mean_q_size[i]
        out["alpha"] = self.alpha[i]
        out["seconds"] = self.seconds[i]
        return out

    def rows(self) -> list[dict[str, Any]]:
        return [self.row(i) for i in range(len(self))]


#: ``callback(agent, epoch, row)``; returning False stops training.
Callback = Callable[[Any, int, dict[str, Any]], "bool | None"]
