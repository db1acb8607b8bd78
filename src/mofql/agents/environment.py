"""What an agent asks of an environment, besides its spaces (:mod:`mofql.agents.spaces`).

Any Gymnasium environment works; these optional attributes of the unwrapped environment refine
what the agents do with it, and the functions below read them with their defaults:

- ``fixed_start`` (bool, default: probed): every reset starts from the same state, so one
  evaluation episode per policy suffices (:func:`has_fixed_start`);
- ``deterministic`` (bool, default: probed): a state and an action determine the next state and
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

Where an environment declares neither ``fixed_start`` nor ``deterministic`` (MO-Gymnasium's
cannot), both are found by trying it (:func:`probe`), never from its name. The caller may give
either for an environment object (:func:`give_properties`, ``mofql train --env-property``),
which wins over what the environment declares and what a probe would find;
:func:`property_sources` says, for a run's record, what each is and where it came from.
"""

from __future__ import annotations

import copy
import math
import time
import weakref
from collections.abc import Iterator
from typing import Any

import gymnasium
import numpy as np
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker

from mofql.kernels.dynamics import CompiledDynamics

#: Resets under these seeds that all give the same observation make a start fixed.
PROBE_SEEDS = (0, 1, 2)
#: Steps of the same actions replayed on two copies of the environment (episode after episode),
#: with different random streams, that must give the same observations, rewards and ends for it
#: to count as deterministic.
PROBE_STEPS = 500

#: The properties the caller may give, probe or declare.
PROPERTIES = ("fixed_start", "deterministic")

# What probing found, per environment object (an environment is probed once).
_probed: weakref.WeakKeyDictionary[Any, dict[str, bool]] = weakref.WeakKeyDictionary()
# How long each probe took, per environment object.
_probe_seconds: weakref.WeakKeyDictionary[Any, float] = weakref.WeakKeyDictionary()
# What the caller said, per environment object.
_given: weakref.WeakKeyDictionary[Any, dict[str, bool]] = weakref.WeakKeyDictionary()


def give_properties(env: gymnasium.Env[Any, Any], **properties: bool) -> gymnasium.Env[Any, Any]:
    """Say what ``env`` is (``fixed_start=True``, ``deterministic=False``): what is given wins
    over the environment's own declaration and over probing, for this environment object (the
    environment itself is not changed). Returns ``env``."""
    for name, value in properties.items():
        if name not in PROPERTIES:
            raise ValueError(
                f"unknown environment property {name!r}; the properties are {', '.join(PROPERTIES)}"
            )
        if not isinstance(value, bool | np.bool_):
            raise ValueError(f"environment property {name} must be true or false, got {value!r}")
    _given.setdefault(env, {}).update({k: bool(v) for k, v in properties.items()})
    return env


def property_sources(env: gymnasium.Env[Any, Any]) -> dict[str, dict[str, Any]]:
    """Each property's value and where it came from: ``given`` (by the caller), ``declared``
    (by the environment) or ``probed`` (:func:`probe`)."""
    given = _given_for(env)
    out = {}
    for name in PROPERTIES:
        if name in given:
            source = "given"
        elif getattr(env.unwrapped, name, None) is not None:
            source = "declared"
        else:
            source = "probed"
        out[name] = {"value": _declared(env, name), "from": source}
    return out


def _flat(space: gymnasium.Space[Any], obs: Any) -> Any:
    try:
        return np.asarray(gymnasium.spaces.flatten(space, obs), dtype=np.float64)
    except (TypeError, ValueError, NotImplementedError):
        return np.asarray(obs)


def _same(a: Any, b: Any) -> bool:
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))


def probe(env: gymnasium.Env[Any, Any]) -> dict[str, bool]:
    """``fixed_start`` and ``deterministic`` of ``env``, found by trying it on copies (the
    caller's environment is not touched), where the environment does not declare them.

    A start is fixed when resets under :data:`PROBE_SEEDS` give the same observation. The
    transitions are deterministic when two copies reset alike, then given different random
    streams (``np_random``, through which Gymnasium environments draw), answer the same random
    actions with the same observations, rewards and ends, episode after episode, for
    :data:`PROBE_STEPS` steps. A probe
    sees only so much: an environment whose noise shows rarely may look deterministic, which
    is why what is read out is always evaluated by rollouts. An environment that cannot be
    copied or tried counts as neither.
    """
    found = _probed.get(env)
    if found is not None:
        return found
    started = time.perf_counter()
    try:
        space = env.observation_space
        starts = []
        for seed in PROBE_SEEDS:
            copy_ = copy.deepcopy(env)
            obs, _ = copy_.reset(seed=seed)
            starts.append(_flat(space, obs))
        fixed = all(_same(starts[0], other) for other in starts[1:])
        # Two copies reset alike (copied before the reset: some environments pickle by their
        # constructor's arguments, so a copy after a reset would not be in its state), then
        # each given its own random stream; episode after episode until PROBE_STEPS steps.
        one, two = copy.deepcopy(env), copy.deepcopy(env)
        actions = copy.deepcopy(env.action_space)
        actions.seed(PROBE_SEEDS[0])
        deterministic = True
        steps = episode = 0
        while deterministic and steps < PROBE_STEPS:
            one.reset(seed=episode)
            two.reset(seed=episode)
            one.unwrapped.np_random = np.random.default_rng([episode, 1])
            two.unwrapped.np_random = np.random.default_rng([episode, 2])
            episode += 1
            while steps < PROBE_STEPS:
                action = actions.sample()
                a, b = one.step(action), two.step(copy.deepcopy(action))
                steps += 1
                deterministic = _same(_flat(space, a[0]), _flat(space, b[0])) and all(
                    _same(x, y) for x, y in zip(a[1:4], b[1:4], strict=True)
                )
                if not deterministic or a[2] or a[3]:
                    break
        found = {"fixed_start": fixed, "deterministic": deterministic}
    except Exception:  # an environment that cannot be copied or stepped so claims nothing
        found = {"fixed_start": False, "deterministic": False}
    _probed[env] = found
    _probe_seconds[env] = time.perf_counter() - started
    return found


def probe_seconds(env: gymnasium.Env[Any, Any]) -> float:
    """The seconds spent probing ``env`` and the environments it wraps (0 where none was)."""
    return sum(_probe_seconds.get(layer, 0.0) for layer in _layers(env))


def _layers(env: gymnasium.Env[Any, Any]) -> Iterator[Any]:
    """``env`` and every environment it wraps, outermost first."""
    inner: Any = env
    yield inner
    while isinstance(inner, gymnasium.Wrapper):
        inner = inner.env
        yield inner


def _given_for(env: gymnasium.Env[Any, Any]) -> dict[str, bool]:
    """What the caller gave for ``env`` or for an environment it wraps (the outermost wins)."""
    found: dict[str, bool] = {}
    for layer in _layers(env):
        for name, value in _given.get(layer, {}).items():
            found.setdefault(name, value)
    return found


def _declared(env: gymnasium.Env[Any, Any], name: str) -> bool:
    given = _given_for(env)
    if name in given:
        return given[name]
    value = getattr(env.unwrapped, name, None)
    if value is not None:
        return bool(value)
    return probe(env)[name]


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


#: The pip package that installs a module an environment may import, where the names differ.
PIP_NAMES = {"Box2D": "box2d", "pygame": "pygame-ce", "cv2": "opencv-python", "yaml": "pyyaml"}


def _missing(env_id: str, exc: BaseException) -> ValueError:
    """A missing dependency of an environment, said in one line with the pip command."""
    if isinstance(exc, ModuleNotFoundError) and exc.name:
        top = exc.name.split(".")[0]
        return ValueError(
            f"environment {env_id!r} needs the Python module {top!r}, which is not installed: "
            f"pip install {PIP_NAMES.get(top, top)}"
        )
    text = " ".join(str(exc).split())
    if "box2d" in text.lower():
        text = "Box2D is not installed: pip install box2d"
    return ValueError(f"environment {env_id!r} needs a package that is not installed ({text})")


def make_env(env_id: str, **kwargs: Any) -> gymnasium.Env[Any, Any]:
    """``gymnasium.make`` that also knows MO-Gymnasium's ids (imported when needed). An id
    that is not registered, or whose environment needs a package that is not installed, is
    one ValueError saying so (with the pip command for the package)."""
    try:
        return gymnasium.make(env_id, **kwargs)
    except gymnasium.error.DependencyNotInstalled as exc:
        raise _missing(env_id, exc) from None
    except ModuleNotFoundError as exc:
        raise _missing(env_id, exc) from None
    except gymnasium.error.Error as first:
        try:
            import mo_gymnasium  # noqa: F401 - registers its environments
        except ModuleNotFoundError:
            raise ValueError(f"unknown environment {env_id!r} ({first}); MO-Gymnasium's "
                             "environments need: pip install mo-gymnasium (or, in a clone of "
                             "mofql, pip install '.[mo]')") from None  # fmt: skip
        try:
            return gymnasium.make(env_id, disable_env_checker=True, **kwargs)
        except (gymnasium.error.DependencyNotInstalled, ModuleNotFoundError) as exc:
            raise _missing(env_id, exc) from None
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
