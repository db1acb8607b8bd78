"""A griffe extension for the API reference: the docstrings' Sphinx roles as Markdown.

mofql's docstrings name other objects with Sphinx roles (``:func:`~mofql.pareto.prune```).
mkdocstrings renders Markdown, where such a role would show as literal text. This rewrites
each role before rendering: a link (an autorefs cross-reference) where the target is an
object the API reference renders (a public name of ``mofql``, or a public member of one),
and inline code otherwise, so that ``mkdocs build --strict`` finds no reference it cannot
resolve. A leading ``~`` shows the last part of the name only, as in Sphinx.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:func|class|data|mod|meth|attr|exc|obj|const):`(~?)([^`]+)`")


#: Rendered beside the public names: the configs' common base, which documents their shared
#: fields (docs/api/agents.md).
ALSO_RENDERED = ("mofql.agents.config.LearningConfig",)


def _rendered_paths() -> set[str]:
    """The canonical and public paths of every object of ``mofql.__all__``, and
    :data:`ALSO_RENDERED`."""
    import mofql

    paths = set(ALSO_RENDERED)
    for name in mofql.__all__:
        obj = getattr(mofql, name)
        paths.add(f"mofql.{name}")
        module = getattr(obj, "__module__", None)
        qualname = getattr(obj, "__qualname__", None)
        if isinstance(module, str) and isinstance(qualname, str):
            paths.add(f"{module}.{qualname}")
    return paths


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every docstring griffe loads (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__()
        self._paths = _rendered_paths()

    def _linked(self, target: str) -> bool:
        if target in self._paths:
            return True
        owner, _, member = target.rpartition(".")
        return owner in self._paths and not member.startswith("_")

    def _replace(self, match: re.Match[str]) -> str:
        short, target = match.group(1), match.group(2).strip()
        target = target.removesuffix("()")
        shown = target.rpartition(".")[2] if short else target
        if self._linked(target):
            return f"[`{shown}`][{target}]"
        return f"`{shown}`"

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(self._replace, obj.docstring.value)
