"""Runs inside a virtual environment with torch and MORL-Baselines (setup_deep.sh): Envelope
Q-learning, a deep MORL baseline, for a side-by-side row of the suite benchmark.

Reads one JSON request on stdin, ``{"env", "gamma", "seed", "steps"}``, trains Envelope for
that many env steps with MORL-Baselines' own minecart settings (its example script: a 4 x 256
network, epsilon 1 to 0.05 over the first quarter of the steps, homotopy over a tenth), then
reads its front out: for each of MORL-Baselines' 100 equally spaced weight vectors, one greedy
episode (``policy_evaluation_mo``), its discounted vector return. Writes
``{"steps", "seconds", "returns"}`` on stdout, ``seconds`` the training time alone.
"""

import json
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore")
# wandb alone is stood in for (log=False sends nothing): the stand-ins come last on the path, so
# the real torch of this venv is found before the stand-in beside it.
sys.path.append(os.path.join(os.path.dirname(os.path.abspath(__file__)), "standins"))

import mo_gymnasium  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from morl_baselines.common.evaluation import policy_evaluation_mo  # noqa: E402
from morl_baselines.common.weights import equally_spaced_weights  # noqa: E402
from morl_baselines.multi_policy.envelope.envelope import Envelope  # noqa: E402


def main() -> None:
    request = json.loads(sys.stdin.readline())
    steps = int(request["steps"])
    torch.set_num_threads(1)  # one core, as every method of the suite benchmark
    env = mo_gymnasium.make(request["env"])
    agent = Envelope(
        env, max_grad_norm=0.1, learning_rate=3e-4, gamma=request["gamma"], batch_size=64,
        net_arch=[256, 256, 256, 256], buffer_size=int(2e6), initial_epsilon=1.0,
        final_epsilon=0.05, epsilon_decay_steps=max(1, steps // 4),
        initial_homotopy_lambda=0.0, final_homotopy_lambda=1.0,
        homotopy_decay_steps=max(1, steps // 10), learning_starts=100, envelope=True,
        gradient_updates=1, target_net_update_freq=1000, tau=1, log=False,
        seed=int(request["seed"]), device="cpu",
    )  # fmt: skip
    t0 = time.perf_counter()
    agent.train(total_timesteps=steps, eval_env=None, reset_num_timesteps=False)
    seconds = time.perf_counter() - t0
    eval_env = mo_gymnasium.make(request["env"])
    eval_env.reset(seed=int(request["seed"]))
    dim = int(np.prod(env.unwrapped.reward_space.shape))
    returns = [
        policy_evaluation_mo(agent, eval_env, w, rep=1)[3].tolist()
        for w in equally_spaced_weights(dim, 100)
    ]
    print(json.dumps({"steps": steps, "seconds": seconds, "returns": returns}))


if __name__ == "__main__":
    main()
