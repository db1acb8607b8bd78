#!/usr/bin/env bash
# Make a throwaway virtual environment with torch (CPU) and MORL-Baselines, for the deep MORL
# baseline of the suite benchmark (envelope_run.py).
#
#   benchmarks/peers/setup_deep.sh [VENV]     (default: benchmarks/peers/.venv-deep)
#
# torch 2.13.0 is the CPU build this machine keeps on disk (a plain `pip install torch` would
# fetch a CUDA build of several GB). MORL-Baselines goes in with --no-deps beside what its
# Envelope imports; wandb is answered by the stand-in beside this script. Prints the python.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${1:-$here/.venv-deep}
if [[ ! -x $venv/bin/python ]]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q torch==2.13.0 "numpy>=1.26" scipy "pymoo==0.6.*" \
        "mo-gymnasium[minecart]==1.3.*" sortedcontainers >&2
    "$venv/bin/pip" install -q --no-deps "morl-baselines==1.3.0" >&2
fi
echo "$venv/bin/python"
