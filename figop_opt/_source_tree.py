"""Python started in a source checkout's root: find the subpackages beside ``figop_opt/``.

In a checkout the exact solvers and the heuristics sit beside the core folder
(``models/``, ``heuristics/``); the installed package has them inside it. Python started
in the checkout's root imports the local ``figop_opt/`` rather than the installed
package, so without this finder ``figop_opt.models`` and ``figop_opt.heuristics`` would
be missing there.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

__all__ = ["install"]

_PACKAGE = "figop_opt"
_HERE = Path(__file__).resolve().parent


class SourceTreeFinder(importlib.abc.MetaPathFinder):
    """Finds ``figop_opt.models`` and ``figop_opt.heuristics`` beside ``figop_opt/``."""

    def __init__(self, root: Path) -> None:
        self._where = {f"{_PACKAGE}.{sub}": root / sub for sub in ("models", "heuristics")}

    def find_spec(
        self, name: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        where = self._where.get(name)
        if where is None:
            return None
        return importlib.util.spec_from_file_location(
            name, where / "__init__.py", submodule_search_locations=[str(where)]
        )


def install() -> None:
    """Add the finder when this folder is a checkout's (no ``models/`` inside it, one
    beside it), once."""
    if (_HERE / "models").is_dir() or not (_HERE.parent / "models" / "__init__.py").is_file():
        return
    if not any(isinstance(f, SourceTreeFinder) for f in sys.meta_path):
        sys.meta_path.append(SourceTreeFinder(_HERE.parent))
