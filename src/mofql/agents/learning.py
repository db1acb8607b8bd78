"""The episode loop of :meth:`mofql.agents.base.FuzzyAgent.learn`: schedules, the env's resets,
the compiled or Python episode, the history, the progress bar and the callback, with signals
held while an epoch is recorded so that an interruption never lands half-way through one."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from mofql.agents.history import Callback, History
from mofql.fuzzy.placed import placing
from mofql.signals import holding_signals

if TYPE_CHECKING:
    from mofql.agents.base import FuzzyAgent

# Shown on the progress bar when the learning step has not been compiled in this process yet.
FIRST_USE_NOTE = "compiling the learning step: up to a few minutes on the first run after install"


def run_epochs(
    agent: FuzzyAgent,
    epochs: int | None,
    steps: int | None,
    callback: Callback | None,
    callback_every: int,
    progress: bool,
) -> History:
    """Run :meth:`~mofql.agents.base.FuzzyAgent.learn` (whose docstring says what each argument
    does) on ``agent``."""
    for name, value in (("epochs", epochs), ("steps", steps)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 0
        ):
            raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    if epochs is not None and steps is not None:
        raise ValueError("give epochs or steps, not both")
    if epochs is None and steps is None:
        if agent.config.steps is not None:
            steps = max(agent.config.steps - agent.steps_trained, 0)
        else:
            epochs = max(agent.config.epochs - agent.epochs_trained, 0)
    if (
        isinstance(callback_every, bool)
        or not isinstance(callback_every, int)
        or callback_every < 1
    ):
        raise ValueError(f"callback_every must be an integer >= 1, got {callback_every!r}")
    by_steps = steps is not None
    budget = int(steps if steps is not None else epochs or 0)
    history = History()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        unit = "step" if by_steps else "epoch"
        bar = tqdm(total=budget, desc=f"{agent.kind} {unit}s", unit=unit)
        if budget and agent.kernels_pending():
            # Otherwise the bar sits at 0 for minutes after an install, with no word.
            bar.set_postfix_str(FIRST_USE_NOTE)
    env = agent.env
    out = agent._out
    compiled = agent._compiled_episode()
    used = 0  # episodes or steps of this call's budget
    k = 0
    agent.last_history = history  # as far as this call gets (see Returns)
    try:
        with holding_signals() as held:
            while used < budget:
                epoch = agent.epochs_trained
                alpha = agent.resolved.alpha_at(epoch, agent.steps_trained)
                agent.alpha = alpha
                agent.epsilon = agent.resolved.epsilon_at(epoch, agent.steps_trained)
                t0 = time.perf_counter()
                if agent._env_seeded:
                    obs, _ = env.reset()
                else:
                    obs, _ = env.reset(seed=agent.env_seed)
                    agent._env_seeded = True
                x = agent._vector(obs)
                limit = budget - used if by_steps else -1
                with placing(agent.rule_base):  # learning alone places rules
                    if compiled is not None:
                        steps_run, ret, disc = compiled(x, out, limit)
                    else:
                        agent._begin(x)
                        steps_run, ret, disc = agent._python_episode(obs, limit)
                seconds = time.perf_counter() - t0
                # An epoch is recorded whole or not at all: a signal landing here waits
                # for the end of the block.
                with held:
                    history.epoch.append(epoch)
                    history.steps.append(steps_run)
                    history.returns.append(ret)
                    history.discounted_returns.append(disc)
                    history.mean_q_size.append(agent.mean_q_size())
                    history.alpha.append(alpha)
                    history.seconds.append(seconds)
                    agent.epochs_trained += 1
                    agent.steps_trained += steps_run
                    agent._on_learned()
                    used += steps_run if by_steps else 1
                    if bar is not None:
                        # The last epoch's rate: the first one includes compiling. Drawn
                        # by update() at most every tenth of a second (tqdm's mininterval),
                        # not at every epoch: episodes can be one step long
                        # (docs/performance.md, short episodes).
                        rate = f"{steps_run / max(seconds, 1e-9):,.0f}"
                        bar.set_postfix(steps=steps_run, steps_per_s=rate, refresh=False)
                        bar.update(steps_run if by_steps else 1)
                last = used >= budget
                due = (k + 1) % callback_every == 0 or last
                stop = (
                    callback is not None and due and callback(agent, epoch, history.row(k)) is False
                )
                k += 1
                if stop:
                    break
    finally:
        if bar is not None:
            bar.close()
    return history
