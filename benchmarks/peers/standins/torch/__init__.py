"""A stand-in for the few names of PyTorch that MORL-Baselines imports at module level.

Pareto Q-learning is tabular and never calls PyTorch; MORL-Baselines' shared modules still
import it (seeding helpers, device checks, a base class). These do nothing.
"""

from . import nn  # noqa: F401


def manual_seed(*args, **kwargs):
    return None


def save(*args, **kwargs):
    return None


class device:  # noqa: N801 - the name MORL-Baselines uses
    def __init__(self, *args, **kwargs):
        pass


class _NoCuda:
    @staticmethod
    def is_available():
        return False

    @staticmethod
    def manual_seed(*args, **kwargs):
        return None


class _Namespace:
    pass


cuda = _NoCuda()
backends = _Namespace()
backends.cudnn = _Namespace()
