"""MkDocs hooks of dynnet's site: no module and no public name of the package goes undocumented.

The API reference has one hand-written page per package area (``docs/api/*.md``), each listing
its modules with ``::: dynnet.module``. A module that no page lists (a new one) gets its reference
on a generated page, ``api/other.md``, so the site always covers the whole package; the page
exists only while some module is missing from the area pages.

``api/index.md`` holds the marker ``PUBLIC_NAMES``; it is replaced by a list of ``dynnet.__all__``,
each name linked to where it is defined. The links are plain autorefs (not optional), so a strict
build fails if a public name is not documented on some page.
"""

from __future__ import annotations

import inspect
import pkgutil
import re
import sys
from pathlib import Path

from mkdocs.structure.files import File

# the package documented is the one beside mkdocs.yml (as mkdocstrings' ``paths: [.]``), not
# whichever dynnet is installed
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
import dynnet  # noqa: E402

DIRECTIVE = re.compile(r"^::: *(dynnet(?:\.\w+)*) *$", re.MULTILINE)
OTHER_PAGE = "api/other.md"
PUBLIC_NAMES = "<!-- PUBLIC_NAMES -->"
SPHINX_ROLE = re.compile(r":\w+:`~?(?:[\w.]*\.)?(\w+)`")  # :class:`~a.B` -> `B` in the list


def documented_modules(api_dir: Path) -> set[str]:
    """The dotted names that the area pages in ``api_dir`` render with ``:::``."""
    return {name for page in api_dir.glob("*.md") for name in DIRECTIVE.findall(page.read_text())}


def package_modules() -> list[str]:
    """Every public module and subpackage of dynnet (no ``_private`` part, no ``__main__``)."""
    found = pkgutil.walk_packages(dynnet.__path__, prefix="dynnet.")
    return sorted(m.name for m in found if not any(p.startswith("_") for p in m.name.split(".")))


def undocumented_modules(api_dir: Path) -> list[str]:
    """The modules of dynnet that no area page lists."""
    documented = documented_modules(api_dir)
    return [name for name in package_modules() if name not in documented]


def on_files(files, config):
    missing = undocumented_modules(Path(config["docs_dir"]) / "api")
    if missing:
        text = "# Other modules\n\nModules not yet listed on an area page of the reference.\n"
        text += "".join(f"\n::: {name}\n" for name in missing)
        files.append(File.generated(config, OTHER_PAGE, content=text))
    return files


def public_names_list() -> str:
    """A Markdown list of ``dynnet.__all__``: each name linked to its definition, its summary."""
    rows = []
    for name in sorted(dynnet.__all__, key=str.lower):
        obj = getattr(dynnet, name)
        target = f"{obj.__module__}.{obj.__qualname__}"
        summary = (inspect.getdoc(obj) or "").split("\n\n")[0].replace("\n", " ")
        summary = SPHINX_ROLE.sub(r"`\1`", summary)
        rows.append(f"* [`dynnet.{name}`][{target}]: {summary}")
    return "\n".join(rows) + "\n"


def on_page_markdown(markdown, page, config, files):
    if PUBLIC_NAMES in markdown:
        markdown = markdown.replace(PUBLIC_NAMES, public_names_list())
    return markdown
