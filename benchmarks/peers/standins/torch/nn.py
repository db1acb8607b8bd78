"""Stand-in for ``torch.nn``: only the base class name is looked up."""


class Module:
    pass
