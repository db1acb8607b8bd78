"""Compiled environment dynamics: how an environment lets whole training episodes run compiled.

An environment whose step can be written as a numba function may offer it, and the agents then
run each training episode as one compiled loop (:mod:`mofql.kernels.episode`) instead of one
Python round trip per step. The protocol has two halves:

- the *move*: an ``@njit`` function ``move(spec, state, action, obs, reward) -> status`` that
  advances the environment by one step in place. ``spec`` is a namedtuple of the
  environment's constants, ``state`` a float64 array of everything that changes (moved in
  place), ``action`` the controller's output (a float64 vector; a Discrete action space gets
  the action index in ``action[0]``; always finite). It writes the next observation, as the
  agent sees it (the flat float64 vector of
  :func:`mofql.agents.spaces.observation_vector`), into ``obs`` and the reward vector into
  ``reward``, and returns :data:`RUNNING`, :data:`TERMINATED` or :data:`TRUNCATED`, the same as
  the environment's own ``step`` would. It is registered for its spec's class with
  :func:`compiled_move`, which lets compiled code find it by type and stay cacheable;
- the environment's method ``compiled_dynamics()``, returning a :class:`CompiledDynamics`: the
  spec, the very state array its Python ``step`` moves, and optionally a ``record`` callback
  that is given the states the compiled loop went through (rows of ``state`` after each step),
  so that whatever the environment keeps in Python (a path, for rendering) stays up to date.

:func:`mofql.agents.environment.compiled_dynamics` decides when an agent may use them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from numba.extending import overload

from mofql._typed import registered, registrar

__all__ = [
    "RUNNING",
    "TERMINATED",
    "TRUNCATED",
    "CompiledDynamics",
    "compiled_move",
    "env_move",
]

#: What a move returns: the episode goes on, it terminated, or it was truncated.
RUNNING, TERMINATED, TRUNCATED = 0, 1, 2

# The registered moves, by the class of their spec.
_MOVES: dict[type, Any] = {}


class CompiledDynamics(NamedTuple):
    """What ``env.compiled_dynamics()`` returns (see the module).

    Attributes:
        spec: the environment's constants, an instance of a namedtuple class registered with
            :func:`compiled_move`.
        state: the float64 array the move advances in place: the environment's own state.
        record: called from Python with the rows of ``state`` the compiled loop went through
            (a float64 array of shape (steps, len(state))), or None.
    """

    spec: Any
    state: Any
    record: Callable[[Any], None] | None = None


def compiled_move(spec_class: type) -> Callable[[Any], Any]:
    """Register an ``@njit`` move as the dynamics of environments whose spec is a
    ``spec_class`` (a namedtuple class). Use as a decorator above ``@njit``."""
    return registrar(_MOVES, spec_class, "spec")


def env_move(spec: Any, state: Any, action: Any, obs: Any, reward: Any) -> int:
    """The move registered for ``spec``'s class, called from compiled code only."""
    raise TypeError("env_move runs inside compiled code only (the move registered for the spec)")


# The typing function's parameters carry no annotations: numba compares its signature with the
# implementation's, annotations included.
@overload(env_move, jit_options={"error_model": "numpy"})
def _env_move(spec, state, action, obs, reward):
    move = registered(_MOVES, spec)
    if move is None:
        return None

    # The registered function itself is called (not recompiled here), so the compiled loop
    # and the environment's Python step run the same machine code, bit for bit.
    def call(spec, state, action, obs, reward):
        return move(spec, state, action, obs, reward)

    return call
