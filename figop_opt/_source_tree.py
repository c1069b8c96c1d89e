"""Python started in a source checkout's root: find the subpackages beside ``figop_opt/``.

In a checkout the exact solvers and the heuristics sit beside the core folder
(``models/``, ``heuristics/``); the installed package has them inside it. Python started
in the checkout's root imports the local ``figop_opt/`` rather than the installed
package, so without this finder ``figop_opt.models`` and ``figop_opt.heuristics`` would
be missing there.
"""

from __future__ import annotations

import os
import sys
from typing import Any

__all__ = ["install"]

_PACKAGE = "figop_opt"
_HERE = os.path.dirname(os.path.realpath(__file__))


class SourceTreeFinder:
    """Finds ``figop_opt.models`` and ``figop_opt.heuristics`` beside ``figop_opt/``
    (a meta path finder; importlib's modules load only when one is asked for, which
    keeps ``import figop_opt`` short)."""

    def __init__(self, root: str) -> None:
        self._where = {
            f"{_PACKAGE}.{sub}": os.path.join(root, sub) for sub in ("models", "heuristics")
        }

    def find_spec(self, name: str, path: object = None, target: object = None) -> Any:
        where = self._where.get(name)
        if where is None:
            return None
        import importlib.util  # late: only when a subpackage is asked for

        return importlib.util.spec_from_file_location(
            name, os.path.join(where, "__init__.py"), submodule_search_locations=[where]
        )


def install() -> None:
    """Add the finder when this folder is a checkout's (no ``models/`` inside it, one
    beside it), once."""
    parent = os.path.dirname(_HERE)
    if os.path.isdir(os.path.join(_HERE, "models")) or not os.path.isfile(
        os.path.join(parent, "models", "__init__.py")
    ):
        return
    if not any(isinstance(f, SourceTreeFinder) for f in sys.meta_path):
        # First: an editable install's finder (of another checkout, say) must not give
        # this checkout's figop_opt the subpackages of that one.
        sys.meta_path.insert(0, SourceTreeFinder(parent))
