"""The documentation site builds strictly, has a page for every docs page, and documents the API.

One strict build (``mkdocs.yml``, any warning fails) of a copy of ``docs/`` with one extra page
that no navigation file lists, into a temporary directory. Skipped only when mkdocs is not
installed and ``DYNNET_REQUIRE_DOCS`` is unset (``.ci/run`` sets it and installs ``.[docs]``).
"""

from __future__ import annotations

import importlib.util
import os
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import dynnet

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
UNLISTED = "zz-unlisted-page.md"

if importlib.util.find_spec("mkdocs") is None and not os.environ.get("DYNNET_REQUIRE_DOCS"):
    pytest.skip("mkdocs is not installed (pip install -e '.[docs]')", allow_module_level=True)

BUILD = """
import logging, sys
from mkdocs.commands.build import build
from mkdocs.config import load_config
logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
try:
    build(load_config(sys.argv[1], docs_dir=sys.argv[2], site_dir=sys.argv[3], strict=True))
except Exception as error:
    sys.exit(f"{type(error).__name__}: {error}")
"""


def _pages(docs: Path) -> list[Path]:
    """Every Markdown page under ``docs``, relative, outside hidden folders (``.mkdocs``)."""
    return sorted(
        path.relative_to(docs) for path in docs.rglob("*.md")
        if not any(part.startswith(".") for part in path.relative_to(docs).parts)
    )  # fmt: skip


def _html(page: Path) -> Path:
    """Where mkdocs (directory URLs) writes ``page``: ``a/b.md`` -> ``a/b/index.html``."""
    return (
        page.parent / "index.html" if page.stem == "index" else page.with_suffix("") / "index.html"
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("docs-site")
    docs = work / "docs"
    shutil.copytree(DOCS, docs)
    (docs / UNLISTED).write_text("# A page no navigation file lists\n\nIt is found by pattern.\n")
    out = work / "site"
    # the notebooks render unexecuted here: .ci/run's build executes them, tests/test_notebooks.py
    # too, and a third execution would add a minute for nothing
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", DYNNET_DOCS_EXECUTE="false")
    done = subprocess.run(
        [sys.executable, "-c", BUILD, str(ROOT / "mkdocs.yml"), str(docs), str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, f"strict docs build failed:\n{done.stderr[-4000:]}"
    return out


def test_every_docs_page_becomes_an_html_page_in_the_navigation(site):
    pages = _pages(DOCS)
    assert Path("index.md") in pages and Path("tutorial.md") in pages
    missing = [str(page) for page in pages if not (site / _html(page)).is_file()]
    assert not missing, f"no HTML page built for {missing}"
    home = (site / "index.html").read_text()
    linked = set(re.findall(r'href="([^"#]*)"', home))
    for page in pages + [Path(UNLISTED)]:
        url = "." if page == Path("index.md") else _html(page).parent.as_posix() + "/"
        assert url in linked, f"{page} is not in the navigation (no link to {url})"


def test_an_unlisted_page_is_added_after_the_listed_ones(site):
    home = (site / "index.html").read_text()
    unlisted = home.index(f'href="{Path(UNLISTED).stem}/"')
    assert home.index('href="testing/"') < unlisted < home.index('href="api/"')


def _anchors(site: Path) -> dict[str, str]:
    """Every ``id`` of the API pages -> the page (relative to the site) that holds it."""
    found = {}
    for page in (site / "api").rglob("index.html"):
        for anchor in re.findall(r'id="(dynnet[\w.]*)"', page.read_text()):
            found.setdefault(anchor, page.relative_to(site).parent.as_posix())
    return found


def _section(page: str, anchor: str) -> str:
    """The HTML of ``page`` from the entry ``anchor`` to the next entry that is not inside it."""
    start = page.index(f'id="{anchor}"')
    for match in re.finditer(r'id="(dynnet[^"]*)"', page[start:]):
        if not match[1].startswith(anchor):
            return page[start : start + match.start()]
    return page[start:]


def test_the_api_reference_documents_every_public_name_and_module(site):
    anchors = _anchors(site)
    assert anchors.get("dynnet.solve.runner.run") == "api/scheduler"
    assert anchors.get("dynnet.network.DynamicNetwork") == "api/network"
    assert "dynnet.network.DynamicNetwork.from_arrays" in anchors
    assert "dynnet.formulas.transition" in anchors
    index = (site / "api" / "index.html").read_text()
    for name in dynnet.__all__:
        obj = getattr(dynnet, name)
        target = f"{obj.__module__}.{obj.__qualname__}"
        assert target in anchors, f"dynnet.{name} ({target}) has no entry in the API reference"
        link = re.search(rf'href="([^"]*#{re.escape(target)})"[^>]*>\s*<code>dynnet\.{name}</code>',
                         index)  # fmt: skip
        assert link, f"api/index.md does not link dynnet.{name} to {target}"
    for module in pkgutil.walk_packages(dynnet.__path__, prefix="dynnet."):
        if not any(part.startswith("_") for part in module.name.split(".")):  # public modules
            assert module.name in anchors, f"module {module.name} is not in the API reference"


def test_numpy_sections_and_sphinx_roles_are_rendered(site):
    run = _section(
        (site / "api" / "scheduler" / "index.html").read_text(), "dynnet.solve.runner.run"
    )
    # the numpy "Parameters" section became a table with the parameters' names
    assert "Parameters" in run and "<code>max_rounds</code>" in run and "<code>engine</code>" in run
    # grouped parameters ("gamma, beta : float") keep their own defaults (0.1 and 0.0)
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", run))
    assert re.search(r" gamma float .*? 0\.1 beta float .*? 0\.0 eps1 ", text), text[:2000]
    # :class:`RoundRecord` became a link to its entry
    link = r'<a [^>]*href="#dynnet\.solve\.records\.RoundRecord"[^>]*><code>RoundRecord</code>'
    assert re.search(link, run)
    for api_page in (site / "api").rglob("*.html"):
        text = api_page.read_text()
        left = re.findall(r":(?:class|func|meth|mod|data|attr|exc):`", text)
        assert not left, f"{api_page.relative_to(site)} shows Sphinx roles as text: {left[:3]}"


def _hooks():
    spec = importlib.util.spec_from_file_location(
        "dynnet_docs_hooks", DOCS / ".mkdocs" / "hooks.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_module_no_area_page_lists_goes_to_the_other_modules_page(tmp_path):
    hooks = _hooks()
    everything = hooks.package_modules()
    assert "dynnet.formulas" in everything and "dynnet.__main__" not in everything
    listed = [name for name in everything if name != "dynnet.formulas"]
    (tmp_path / "area.md").write_text("# Area\n" + "".join(f"\n::: {n}\n" for n in listed))
    assert hooks.undocumented_modules(tmp_path) == ["dynnet.formulas"]
