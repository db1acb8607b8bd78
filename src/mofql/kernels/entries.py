"""The compiled step's entry points from Python, cached on disk or not.

numba's on-disk cache keeps one index per function, listing every signature compiled for it,
and reads the whole index back by unpickling the argument types. A bundle class of a rule base
kind or of compiled env dynamics defined outside mofql (in a user's script or a test module)
would enter that index, and every later process that cannot import its module would fail to
load the function at all. So the entry points come in two sets: the cached ones, for bundles of
mofql's own classes, and twins compiled in memory only, for anything else
(:func:`entries_for`). The functions they call take no bundle of a kind (or are inlined), so
the twins are the only entries a foreign class reaches.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

from numba import njit

from mofql.kernels import bundles, episode, step

__all__ = ["Entries", "entries_for", "is_own"]


class Entries(NamedTuple):
    """The compiled functions an agent calls from Python."""

    new_step_state: Any
    mofql_step: Any
    fql_step: Any
    policy_output: Any
    mofql_env_episode: Any


CACHED = Entries(
    bundles.new_step_state,
    step.mofql_step,
    step.fql_step,
    step.policy_output,
    episode.mofql_env_episode,
)


@functools.cache
def _in_memory() -> Entries:
    return Entries(*(njit(error_model="numpy")(f.py_func) for f in CACHED))


def is_own(value: Any) -> bool:
    """Whether ``value``'s class is defined in mofql (its module importable wherever mofql is)."""
    return type(value).__module__.split(".")[0] == "mofql"


def entries_for(*bundles_: Any) -> Entries:
    """The entry points for these bundles (a rule base's grid, an env's spec): the cached ones
    where every bundle's class is mofql's own, else the in-memory twins."""
    return CACHED if all(is_own(b) for b in bundles_) else _in_memory()
