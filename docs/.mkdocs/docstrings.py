"""A griffe extension: dynnet's numpy docstrings, rendered right by mkdocstrings.

Four rewrites of every docstring of the package, before mkdocstrings parses and renders it.

Sphinx roles become cross-references. dynnet's numpy-style docstrings name other objects the
Sphinx way (``:class:`~dynnet.nodes.Node```, ``:func:`run```). mkdocstrings does not read roles,
so each one is rewritten into an *optional* autorefs reference: a link where the name resolves to
an object documented on the site, plain code otherwise (never a broken link, so strict builds do
not depend on which names are documented). Names resolve like Python's: from the object outwards
to its module, then as an absolute path; aliases (``dynnet.run``) resolve to where the object is
defined (``dynnet.solve.runner.run``), the identifier mkdocstrings gives its heading.

Prose after a Parameters section's entries (a paragraph at the entries' indentation, after a
blank line, that is no ``name : type`` entry) starts a Notes section: the numpy parser would read
its words as parameter names.

Grouped parameters (``gamma, beta : float`` in a Parameters section) become one entry each:
griffe's numpy parser gives every name of a group the first one's default (``beta`` would show
``gamma``'s 0.1).

Doctest blocks outside an Examples section (a module docstring's ``>>>`` lines) become fenced
code: as Markdown, their output lines would run into the text, and a line ``[a]`` followed by
``['b']`` would be read as a link to ``'b'``.
"""

from __future__ import annotations

import html
import re

import griffe

ENTRY = re.compile(r"^ *\*{0,2}\w+(?:, *\*{0,2}\w+)*(?: *:.*)?$")
GROUPED = re.compile(r"^(?P<indent> *)(?P<names>\w+(?:, *\w+)+) *: *(?P<type>.*)$")
ROLE = re.compile(
    r":(?:class|func|meth|mod|data|attr|exc|obj|const):`(?P<tilde>~?)(?P<name>[^`]+)`"
)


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


def _section_of(lines: list[str], i: int, section: str) -> str:
    """The numpy section line ``i`` starts (a header underlined by dashes), else ``section``."""
    if i + 1 < len(lines) and lines[i].strip() and set(lines[i + 1].strip()) == {"-"}:
        return lines[i].strip()
    return section


def notes_after_parameters(text: str) -> str:
    """``text`` with a Notes header before prose that follows a Parameters section's entries."""
    lines, out, section, indent = text.splitlines(), [], "", 0
    for i, line in enumerate(lines):
        header = _section_of(lines, i, section)
        if header != section:
            section, indent = header, len(line) - len(line.lstrip())
        prose = (
            section.endswith("Parameters") and i > 0 and not lines[i - 1].strip()
            and line.strip() and len(line) - len(line.lstrip()) == indent
            and not ENTRY.match(line)
        )  # fmt: skip
        if prose:
            out.extend([f"{' ' * indent}Notes", f"{' ' * indent}-----"])
            section = "Notes"
        out.append(line)
    return "\n".join(out)


def split_grouped_parameters(text: str) -> str:
    """``text`` with each ``a, b : type`` entry of a Parameters section written once per name."""
    lines, out, i, section = text.splitlines(), [], 0, ""
    while i < len(lines):
        line = lines[i]
        section = _section_of(lines, i, section)
        grouped = GROUPED.match(line) if section.endswith("Parameters") else None
        if grouped is None:
            out.append(line)
            i += 1
            continue
        indent = len(grouped["indent"])
        end = i + 1
        while end < len(lines) and (
            not lines[end].strip() or len(lines[end]) - len(lines[end].lstrip()) > indent
        ):
            end += 1
        while end > i + 1 and not lines[end - 1].strip():  # blank lines stay between entries
            end -= 1
        for name in re.split(r", *", grouped["names"]):
            out.append(f"{grouped['indent']}{name} : {grouped['type']}")
            out.extend(lines[i + 1 : end])
        i = end
    return "\n".join(out)


def fence_doctests(text: str) -> str:
    """``text`` with each ``>>>`` block outside an Examples section (up to a blank line) fenced."""
    lines, out, i, section, fenced = text.splitlines(), [], 0, "", False
    while i < len(lines):
        line = lines[i]
        section = _section_of(lines, i, section)
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if fenced or section == "Examples" or not line.lstrip().startswith(">>>"):
            out.append(line)
            i += 1
            continue
        indent = line[: len(line) - len(line.lstrip())]
        end = i
        while end < len(lines) and lines[end].strip():
            end += 1
        out.extend([f"{indent}```pycon", *lines[i:end], f"{indent}```"])
        i = end
    return "\n".join(out)


class DynnetDocstrings(griffe.Extension):
    """Rewrite the sections, doctests and Sphinx roles of every docstring of a package."""

    def on_package(self, *, pkg: griffe.Module, **kwargs) -> None:
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if obj.docstring is not None:
                text = notes_after_parameters(obj.docstring.value)
                text = fence_doctests(split_grouped_parameters(text))
                obj.docstring.value = rewrite(obj, text)
            stack.extend(member for member in obj.members.values() if not member.is_alias)
