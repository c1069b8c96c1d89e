"""The documentation: it builds with warnings as errors, and every Python block and
every command of its pages (and of README.md) runs as written."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)
#: The ``figop`` command, as the installed entry point runs it.
FIGOP = [sys.executable, "-c", "import sys; from figop_opt.cli.entry import main; sys.exit(main())"]


def _blocks(page: Path, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)


def _commands(page: Path) -> list[str]:
    """The ``$ figop ...`` lines of a page's console blocks, in order."""
    return [
        line[2:].strip()
        for block in _blocks(page, "console")
        for line in block.splitlines()
        if line.startswith("$ ")
    ]


def test_every_page_is_in_the_build_and_has_examples() -> None:
    """The guides each show Python or commands; the pages are those the index links."""
    guides = [p for p in PAGES if p.parent.name == "guide"]
    assert len(guides) >= 6
    for page in guides:
        if page.name != "command-line.md":
            assert _blocks(page, "python") or _commands(page), page.name


@pytest.mark.slow
def test_the_documentation_builds_without_a_warning(tmp_path: Path) -> None:
    """``sphinx-build -W``: a broken reference, a bad docstring or a page left out of
    every toctree fails the build."""
    done = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         str(DOCS), str(tmp_path / "html")],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    assert (tmp_path / "html" / "api" / "figop_opt.heuristics.gls.html").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in PAGES if _blocks(p, "python")], ids=lambda p: p.name)
def test_a_pages_python_runs(page: Path, tmp_path: Path) -> None:
    """A page's Python blocks run in order in one fresh interpreter, from a folder that
    is not the clone's root."""
    script = "\n\n".join(_blocks(page, "python"))
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True,
        timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.mark.slow
@pytest.mark.parametrize(
    "page", [p for p in [*PAGES, ROOT / "README.md"] if _commands(p)], ids=lambda p: p.name
)
def test_a_pages_commands_run(page: Path, tmp_path: Path) -> None:
    """A page's commands run in order in one folder (a later one may read what an
    earlier one wrote), each with exit status 0."""
    for command in _commands(page):
        argv = shlex.split(command)
        assert argv[0] == "figop", command
        done = subprocess.run(
            [*FIGOP, *argv[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=600,
            check=False,
        )  # fmt: skip
        assert done.returncode == 0, f"{command}: {done.stderr[-2000:]}"
