"""A stand-in for Weights & Biases: MORL-Baselines imports it; with log=False nothing is sent."""

config: dict = {}


def init(*args, **kwargs):
    return None


def log(*args, **kwargs):
    return None


class Table:
    def __init__(self, *args, **kwargs):
        pass
