"""Where a cold start's compile time goes: every numba compilation of a first run, timed.

Run from a checkout with the package installed:

    python benchmarks/bench_compile.py                      # the game, the paper preset
    python benchmarks/bench_compile.py --env deep-sea-treasure-concave-v0 --top 30

Each measurement runs in a fresh interpreter with an empty numba cache of its own
(NUMBA_CACHE_DIR in a temporary folder), so nothing compiled earlier is reused: it trains one
epoch (or a few hundred steps) and reads the model's front out, as the first ``mofql train``
does. numba's compile events give, per function and type signature, the time spent compiling it;
"self" leaves out the functions compiled inside it (a kernel's callees are compiled when the
kernel is), "total" keeps them. A second run in the same cache shows what loading the cache
costs. Nothing here asserts a time: it prints.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

PROBE = r"""
import json, sys, time
from numba.core import event

listener = event.RecordingListener()
event.register("numba:compile", listener)
started = time.perf_counter()
from mofql import MOFQL
from mofql.agents.presets import default_preset, preset_config
from mofql.envs import ReachAvoidEnv, make_env

env_id, preset = sys.argv[1], sys.argv[2]
env = ReachAvoidEnv() if env_id == "game" else make_env(env_id)
name = preset or default_preset(env)
config = preset_config(name, epochs=1, steps=None if name == "paper" else 500)
agent = MOFQL(env, config, seed=0)
set_up = time.perf_counter()
agent.learn()
learned = time.perf_counter()
learned_at = time.time()  # the clock of numba's event stamps
agent.evaluate(ref=None if env_id == "game" else [-1e3] * agent.n_objectives)
done = time.perf_counter()

rows, stack = [], []
for stamp, ev in listener.buffer:
    if ev.is_start:
        stack.append([stamp, 0.0])
        continue
    begun, children = stack.pop()
    total = stamp - begun
    if stack:
        stack[-1][1] += total
    func = ev.data["dispatcher"].py_func
    where = f"{getattr(func, '__module__', '?')}.{getattr(func, '__qualname__', func)}"
    rows.append({"function": where, "signature": str(ev.data["args"]), "total": total,
                 "self": total - children,
                 "phase": "evaluate" if begun > learned_at else "learn"})
print(json.dumps({"set_up": set_up - started, "learn": learned - set_up,
                  "evaluate": done - learned, "rows": rows}))
"""


def measure(env_id: str, preset: str, cache: str) -> dict:
    environment = {**os.environ, "NUMBA_CACHE_DIR": cache}
    proc = subprocess.run([sys.executable, "-c", PROBE, env_id, preset], env=environment,
                          capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="game", help="an env id, or 'game' (the default)")
    parser.add_argument("--preset", default="", help="paper or front (default: the env's)")
    parser.add_argument("--top", type=int, default=25, help="rows of the table (25)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        cold = measure(args.env, args.preset, cache)
        warm = measure(args.env, args.preset, cache)
    rows = cold["rows"]
    compiled = sum(r["self"] for r in rows)
    print(f"{args.env}, preset {args.preset or 'of the env'}")
    for label, run in (("cold cache", cold), ("warm cache", warm)):
        print(f"  {label}: set-up {run['set_up']:.1f} s, first learn() {run['learn']:.1f} s, "
              f"evaluate {run['evaluate']:.1f} s")  # fmt: skip
    print(f"  {len(rows)} compilations, {compiled:.1f} s in all "
          f"({len({r['function'] for r in rows})} functions)")  # fmt: skip
    for phase in ("learn", "evaluate"):
        seconds = sum(r["self"] for r in rows if r["phase"] == phase)
        print(f"  compiled during {phase}: {seconds:.1f} s")
    print()
    by_function: dict[str, list[dict]] = {}
    for r in rows:
        by_function.setdefault(r["function"], []).append(r)
    table = sorted(by_function.items(), key=lambda kv: -sum(r["self"] for r in kv[1]))
    print("| function | specialisations | self (s) | largest total (s) | compiled during |")
    print("| --- | ---: | ---: | ---: | --- |")
    for name, specs in table[: args.top]:
        self_time = sum(r["self"] for r in specs)
        total = max(r["total"] for r in specs)
        phases = "/".join(sorted({r["phase"] for r in specs}, reverse=True))
        print(f"| `{name}` | {len(specs)} | {self_time:.2f} | {total:.2f} | {phases} |")


if __name__ == "__main__":
    main()
