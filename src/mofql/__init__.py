"""mofql: multi-objective fuzzy Q-learning for continuous state and action spaces.

The package is organised as the algorithm is:

- :mod:`mofql.pareto`: dominance, the set operators, hypervolume, crowding distance, pruning and
  the direction choice (all objectives maximised);
- :mod:`mofql.selection`: the normalised-hypervolume softmax used to explore;
- :mod:`mofql.fuzzy`: the Takagi-Sugeno fuzzy inference system (partitions, rules, firing);
- :mod:`mofql.agents`: MOFQL, FQL and the weighted-sum baseline, policies and evaluation;
- :mod:`mofql.metrics`: IGD and convex-hull support of fronts;
- :mod:`mofql.envs`: the paper's reach-avoid game, registered as ``mofql/reach-avoid-v0``.
"""

import sys

try:
    from mofql._version import __version__
    from mofql.agents import (
        FQL,
        MOFQL,
        Evaluation,
        FQLConfig,
        FuzzyPolicy,
        History,
        MOFQLConfig,
        evaluate_policies,
        weighted_sum_fql,
    )
    from mofql.envs import REACH_AVOID_ID, ReachAvoidEnv, register_envs
    from mofql.fuzzy import CrispPartition, RuleBase, TriangularPartition
    from mofql.fuzzy.placed import Placed, PlacedRules
    from mofql.pareto import (
        choose_by_angle,
        choose_by_weights,
        crowding_distance,
        direction_angles,
        hypervolume,
        nondominated,
        nondominated_mask,
        prune,
        set_add,
        set_sub,
        simplex_lattice,
    )
    from mofql.selection import normalize_hypervolumes, softmax

    register_envs()
except KeyboardInterrupt:
    # ``python -m mofql`` interrupted while Python imports the package (numpy, numba,
    # gymnasium), before the command's own code could catch it: said as the ``mofql`` command
    # says it. While ``-m`` imports the package, sys.argv[0] is "-m".
    if sys.argv[:1] == ["-m"]:
        print("mofql: interrupted while starting; nothing was done", file=sys.stderr)
        raise SystemExit(130) from None
    raise

__all__ = [
    "FQL",
    "MOFQL",
    "REACH_AVOID_ID",
    "CrispPartition",
    "Evaluation",
    "FQLConfig",
    "FuzzyPolicy",
    "History",
    "MOFQLConfig",
    "Placed",
    "PlacedRules",
    "ReachAvoidEnv",
    "RuleBase",
    "TriangularPartition",
    "__version__",
    "choose_by_angle",
    "choose_by_weights",
    "crowding_distance",
    "direction_angles",
    "evaluate_policies",
    "hypervolume",
    "nondominated",
    "nondominated_mask",
    "normalize_hypervolumes",
    "prune",
    "register_envs",
    "set_add",
    "set_sub",
    "simplex_lattice",
    "softmax",
    "weighted_sum_fql",
]
