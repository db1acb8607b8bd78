"""Named sets of hyper-parameters: the paper's rules, and the rules that find whole fronts.

A preset is a partial :class:`~mofql.agents.config.MOFQLConfig`: the fields it sets, over the
config's defaults (which are the paper's). ``mofql train`` picks one by the environment
(:func:`default_preset`) unless ``--preset`` names one, and any flag given overrides it.

- ``paper``: everything as the paper (Algorithm 1, Section 5.1): the default for the
  reach-avoid game, so that every reproduced number stays what it is.
- ``front``: the rules beyond the paper (docs/paper-notes.md, "Beyond the paper"), the default
  for every other environment. Its values were chosen by ``benchmarks/bench_baselines.py``
  (docs/benchmarks.md shows the runs that chose them).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from mofql.agents.config import MOFQLConfig
from mofql.agents.environment import preferred_preset

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "front": {
        # The discount most MORL work and libraries run these environments at (the paper's 0.8
        # is its game's): long episodes with a goal at the end need it near 1.
        "gamma": 0.99,
        # TD targets from the successor's whole front, each moving one vector (no phantom
        # mixtures of continuations): on deterministic transitions the nearest, by each rule's
        # own error; on noisy ones the vector of its rank along the front (a noisy set does not
        # collapse onto one vector), by its error against the fired rules' blended vectors
        # (docs/paper-notes.md). The whole front, but the H lines of (22) on rules placed where
        # the agent goes with more than two objectives, where summing the fired rules' fronts
        # costs most of a step ("auto").
        "targets": "auto",
        "pairing": "auto",
        "td_error": "auto",
        # Each rule and action at its own pace: 1 at the first visit, then 1/sqrt(n); a crisp
        # table with deterministic transitions at 1 throughout (the exact set backup).
        "step_size": "auto",
        "visit_power": 0.5,
        "alpha_0": 1.0,
        "alpha_end": 0.01,
        # A trade-off direction per episode, followed greedily; random steps fall from all to
        # 5 % over the budget (sparse goals need the greedy end, deep fronts the random start).
        "selector": "direction-greedy",
        "epsilon": 1.0,
        "epsilon_end": 0.05,
        # Every learned trade-off read out where the environment allows it.
        "readout": "auto",
        # Every non-dominated vector where the sets are exact (a crisp table, deterministic
        # transitions), up to a memory bound; 30 on other crisp tables; on fuzzy tables
        # fewer as the objectives grow (mofql.agents.qtables.auto_k_max).
        "K_max": "auto",
        # The hypervolume reference 1 % of each reward's range below the lowest return, so
        # that a policy with none of one objective (no gold, no treasure) still counts.
        "ref_margin": 0.01,
        "steps": 200_000,
    },
}


#: Per preset, by the number of objectives (the last entry holds for more): see
#: objective_defaults. The paper's rules pay for the H lines and for exact n-dimensional
#: hypervolumes of every action's set at every step, so they get fewer lines and smaller sets
#: as n grows; the front preset uses neither the lines (its targets are whole fronts) nor the
#: selection hypervolume, so it keeps K_max and only shrinks the unused lattice.
OBJECTIVE_DEFAULTS: dict[str, dict[int, dict[str, Any]]] = {
    "paper": {
        2: {},
        3: {"H": 4},  # 10 lines
        4: {"H": 3, "K_max": 15},  # 10 lines
        5: {"H": 2, "K_max": 10, "policy_partitions": 2},  # 5 lines, 15 policies
        6: {"H": 2, "K_max": 10, "policy_partitions": 2},  # 6 lines, 21 policies
    },
    "front": {
        2: {},
        # Rank pairing needs the order of a two-objective front; beyond two, each target
        # moves the vector nearest it, by the blended error on a fuzzy table and each rule's
        # own error on a crisp one (td_error "auto"; docs/benchmarks.md).
        3: {"H": 2, "pairing": "matched"},
        4: {"H": 2, "policy_partitions": 2, "pairing": "matched"},
    },
}


def default_preset(env: gym.Env[Any, Any] | None) -> str:
    """The preset an environment declares (its ``preferred_preset``, see
    :mod:`mofql.agents.environment`: ``paper`` for the reach-avoid game, the default
    environment when ``env`` is None), else ``front``."""
    if env is None:
        return "paper"
    declared = preferred_preset(env)
    if declared is None:
        return "front"
    if declared not in PRESETS:
        raise ValueError(
            f"{type(env.unwrapped).__name__}.preferred_preset is {declared!r}, not a preset "
            f"({', '.join(PRESETS)})"
        )
    return declared


def objective_defaults(name: str, n_objectives: int) -> dict[str, Any]:
    """The fields a preset sets by the number of objectives (nothing for two).

    Beyond two objectives the H lines of (21) are a simplex lattice of H - 1 partitions, with
    C(H + n - 2, n - 1) lines, and the policies extracted one of ``policy_partitions``: both
    grow fast with n (1,287 lines for H = 9 at n = 6), and the paper's selection computes
    exact n-dimensional hypervolumes. :data:`OBJECTIVE_DEFAULTS` holds what each preset sets;
    ``benchmarks/bench_step.py --objectives`` measures what they cost (docs/performance.md).
    """
    if isinstance(n_objectives, bool) or not isinstance(n_objectives, int) or n_objectives < 2:
        raise ValueError(f"n_objectives must be an integer >= 2, got {n_objectives!r}")
    table = OBJECTIVE_DEFAULTS.get(name)  # a preset without a table sets nothing by n
    if table is None:
        return {}
    return dict(table[min(n_objectives, max(table))])


def preset_config(name: str, *, n_objectives: int = 2, **overrides: Any) -> MOFQLConfig:
    """The config of preset ``name`` for ``n_objectives`` objectives, with ``overrides``
    (config fields) on top."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; the presets are {', '.join(PRESETS)}")
    return MOFQLConfig(**{**PRESETS[name], **objective_defaults(name, n_objectives), **overrides})
