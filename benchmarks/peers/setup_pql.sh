#!/usr/bin/env bash
# Make a throwaway virtual environment with MORL-Baselines' Pareto Q-learning (the peer).
#
#   benchmarks/peers/setup_pql.sh [VENV]     (default: benchmarks/peers/.venv)
#
# MORL-Baselines declares torch and wandb as requirements, but its PQL uses neither: it is
# installed with --no-deps next to the light packages PQL needs, and the stand-ins beside this
# script answer the two imports (pql_worker.py puts them on the path). Prints the venv's python.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${1:-$here/.venv}
if [[ ! -x $venv/bin/python ]]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q "numpy>=1.26" scipy "pymoo==0.6.*" "mo-gymnasium==1.3.*" \
        sortedcontainers >&2
    "$venv/bin/pip" install -q --no-deps "morl-baselines==1.3.0" >&2
fi
echo "$venv/bin/python"
