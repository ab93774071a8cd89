"""A griffe extension: Sphinx roles in dynnet's docstrings become mkdocstrings cross-references.

dynnet's numpy-style docstrings name other objects the Sphinx way (``:class:`~dynnet.nodes.Node```,
``:func:`run```). mkdocstrings does not read roles, so this extension rewrites each one, before
the docstrings are rendered, into an *optional* autorefs reference: a link where the name resolves
to an object documented on the site, plain code otherwise (never a broken link, so strict builds do
not depend on which names are documented). Names resolve like Python's: from the object outwards
to its module, then as an absolute path; aliases (``dynnet.run``) resolve to where the object is
defined (``dynnet.scheduler.run``), the identifier mkdocstrings gives its heading.
"""

from __future__ import annotations

import html
import re

import griffe

ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj|const):`(?P<tilde>~?)(?P<name>[^`]+)`")


def _canonical(collection, path: str) -> str | None:
    """The path where the object named ``path`` is defined, or None if griffe does not know it."""
    try:
        found = collection.get_member(path)
        return found.canonical_path if found is not None else None
    except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def resolve(obj: griffe.Object, name: str) -> str | None:
    """The canonical path of ``name`` as written in ``obj``'s docstring, or None."""
    collection = obj.modules_collection
    scope: griffe.Object | None = obj
    while scope is not None:
        if name.split(".")[0] in scope.members:
            return _canonical(collection, f"{scope.path}.{name}")
        scope = scope.parent
    return _canonical(collection, name)


def rewrite(obj: griffe.Object, text: str) -> str:
    """``text`` with every Sphinx role replaced by an optional cross-reference."""

    def replace(match: re.Match) -> str:
        name = match["name"].removesuffix("()")
        shown = name.rsplit(".", 1)[-1] if match["tilde"] else name
        target = resolve(obj, name)
        code = f"<code>{html.escape(shown)}</code>"
        if target is None:
            return code
        return f'<autoref identifier="{html.escape(target)}" optional>{code}</autoref>'

    return ROLE.sub(replace, text)


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every docstring in a loaded package."""

    def on_package(self, *, pkg: griffe.Module, **kwargs) -> None:
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if obj.docstring is not None:
                obj.docstring.value = rewrite(obj, obj.docstring.value)
            stack.extend(member for member in obj.members.values() if not member.is_alias)
