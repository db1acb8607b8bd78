"""The agents: MOFQL (Algorithm 1), single-objective FQL and its weighted-sum baseline."""

from mofql.agents.config import FQLConfig, MOFQLConfig
from mofql.agents.fql import FQL, weighted_sum_fql
from mofql.agents.history import History
from mofql.agents.mofql import MOFQL
from mofql.agents.policy import Evaluation, FuzzyPolicy, default_reference, evaluate_policies

__all__ = [
    "FQL",
    "MOFQL",
    "Evaluation",
    "FQLConfig",
    "FuzzyPolicy",
    "History",
    "MOFQLConfig",
    "default_reference",
    "evaluate_policies",
    "weighted_sum_fql",
]
