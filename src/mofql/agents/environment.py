"""What an agent asks of an environment, besides its spaces (:mod:`mofql.agents.spaces`).

Any Gymnasium environment works; these optional attributes of the unwrapped environment refine
what the agents do with it, and the functions below read them with their defaults:

- ``fixed_start`` (bool, default False): every reset starts from the same state, so one
  evaluation episode per policy suffices (:func:`has_fixed_start`);
- ``deterministic`` (bool, default False): a state and an action determine the next state and
  the reward, so a policy can be read out by tracking a return vector (:func:`is_deterministic`,
  :mod:`mofql.agents.tracking`);
- ``extraction_angle_max`` (radians in (0, pi/2], default pi/2): the policies of a
  two-objective agent are extracted at angles up to this one (:func:`extraction_angle_max`);
- ``registry_id`` and ``constructor_kwargs`` (JSON-ready): how to make the environment again
  when it was made directly rather than by ``gymnasium.make`` (:func:`remake_record`);
- ``preferred_preset`` (a preset name): the hyper-parameters the environment is meant to be
  trained with by default (the paper's game: the ``paper`` preset;
  :func:`mofql.agents.presets.default_preset`);
- ``compiled_dynamics()`` (a method): its step as compiled code, so that whole training
  episodes run compiled (:mod:`mofql.kernels.dynamics`, :func:`compiled_dynamics`).

Environments made by ``gymnasium.make`` whose code cannot declare these (MO-Gymnasium's) are
described by their registered id in :data:`KNOWN_PROPERTIES`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker

from mofql.kernels.dynamics import CompiledDynamics

#: What is known of registered environments that declare nothing themselves, by id: Deep Sea
#: Treasure always starts at the top-left cell and moves deterministically; the mountain cars
#: start at a random position and move deterministically from there.
KNOWN_PROPERTIES: dict[str, dict[str, bool]] = {
    **{
        env_id: {"fixed_start": True, "deterministic": True}
        for env_id in (
            "deep-sea-treasure-v0",
            "deep-sea-treasure-concave-v0",
            "deep-sea-treasure-mirrored-v0",
        )
    },
    **{
        env_id: {"fixed_start": False, "deterministic": True}
        for env_id in (
            "mo-mountaincar-v0",
            "mo-mountaincar-timemove-v0",
            "mo-mountaincar-timeseq-v0",
        )
    },
}


def _declared(env: gymnasium.Env[Any, Any], name: str) -> bool:
    value = getattr(env.unwrapped, name, None)
    if value is not None:
        return bool(value)
    spec = env.spec if env.spec is not None else env.unwrapped.spec
    known = KNOWN_PROPERTIES.get(spec.id, {}) if spec is not None else {}
    return bool(known.get(name, False))


def has_fixed_start(env: gymnasium.Env[Any, Any]) -> bool:
    """Whether every episode of ``env`` starts from the same state (its ``fixed_start``)."""
    return _declared(env, "fixed_start")


def is_deterministic(env: gymnasium.Env[Any, Any]) -> bool:
    """Whether ``env``'s transitions and rewards are deterministic (its ``deterministic``)."""
    return _declared(env, "deterministic")


def extraction_angle_max(env: gymnasium.Env[Any, Any]) -> float:
    """The largest policy-extraction angle ``env`` declares (default pi/2, the whole quarter)."""
    value = getattr(env.unwrapped, "extraction_angle_max", math.pi / 2)
    angle = float(value)
    if not 0.0 < angle <= math.pi / 2:
        raise ValueError(
            f"{type(env.unwrapped).__name__}.extraction_angle_max must lie in (0, pi/2], "
            f"got {value!r}"
        )
    return angle


def remake_record(env: gymnasium.Env[Any, Any]) -> dict[str, Any] | None:
    """``{"id", "kwargs"}`` that make ``env`` again, if it declares them (else None)."""
    unwrapped = env.unwrapped
    env_id = getattr(unwrapped, "registry_id", None)
    kwargs = getattr(unwrapped, "constructor_kwargs", None)
    if not isinstance(env_id, str) or not isinstance(kwargs, dict):
        return None
    return {"id": env_id, "kwargs": dict(kwargs)}


def make_env(env_id: str, **kwargs: Any) -> gymnasium.Env[Any, Any]:
    """``gymnasium.make`` that also knows MO-Gymnasium's ids (imported when needed)."""
    try:
        return gymnasium.make(env_id, **kwargs)
    except gymnasium.error.Error as first:
        try:
            import mo_gymnasium  # noqa: F401 - registers its environments
        except ModuleNotFoundError:
            raise ValueError(f"unknown environment {env_id!r} ({first}); MO-Gymnasium's "
                             "environments need: pip install mo-gymnasium (or, in a clone of "
                             "mofql, pip install '.[mo]')") from None  # fmt: skip
        try:
            return gymnasium.make(env_id, disable_env_checker=True, **kwargs)
        except gymnasium.error.Error as exc:
            raise ValueError(f"unknown environment {env_id!r} ({exc})") from None


# Wrappers of gymnasium.make that change nothing a training episode sees.
_TRANSPARENT_WRAPPERS = (OrderEnforcing, PassiveEnvChecker)


def compiled_dynamics(env: gymnasium.Env[Any, Any]) -> CompiledDynamics | None:
    """The compiled dynamics of ``env`` if a training episode may run on them, else None.

    They apply when the unwrapped environment's own class defines ``compiled_dynamics`` (a
    subclass, which may step differently, must declare it again) and ``env`` is wrapped by
    nothing but ``gymnasium.make``'s order and passive checks (any other wrapper may change
    what an episode sees, so the Python loop obeys it).
    """
    inner: Any = env
    while isinstance(inner, gymnasium.Wrapper):
        if type(inner) not in _TRANSPARENT_WRAPPERS:
            return None
        inner = inner.env
    if "compiled_dynamics" not in type(inner).__dict__:
        return None
    dynamics = inner.compiled_dynamics()
    if not isinstance(dynamics, CompiledDynamics):
        raise ValueError(
            f"{type(inner).__name__}.compiled_dynamics() must return a "
            f"mofql.kernels.dynamics.CompiledDynamics, got {type(dynamics).__name__}"
        )
    return dynamics


def preferred_preset(env: gymnasium.Env[Any, Any]) -> str | None:
    """The preset ``env`` declares it is meant to be trained with (its ``preferred_preset``)."""
    value = getattr(env.unwrapped, "preferred_preset", None)
    return None if value is None else str(value)
