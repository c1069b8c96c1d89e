"""The ``figop`` command line.

- :mod:`figop_opt.cli.entry`: the ``figop`` script's entry point (a Ctrl-C while the
  command line loads is one line and exit status 130);
- :mod:`figop_opt.cli.parser`: the commands and their options;
- :mod:`figop_opt.cli.commands`: the solving, evaluating, generating and certifying
  commands, and :func:`main`;
- :mod:`figop_opt.cli.world`: the world commands (``mission``, ``study``, ``show``,
  ``publish``, ...);
- :mod:`figop_opt.cli.args`: option types that name the option in their errors.

Bad input (a missing or malformed file, a bad option value) prints one line on stderr
and exits with status 2, without a traceback; nothing already written is changed.

``main`` and ``build_parser`` are loaded when first asked for, so that importing the
entry point stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["DEMO_CASES", "build_parser", "main"]


def __getattr__(name: str) -> Any:
    """``main``, ``build_parser`` and ``DEMO_CASES``, from the modules that hold them."""
    if name in ("main", "DEMO_CASES"):
        # On demand: the commands load the solvers; the entry point imports this package
        # first, inside its Ctrl-C guard.
        from figop_opt.cli import commands  # lazy: see the comment above

        return getattr(commands, name)
    if name == "build_parser":
        from figop_opt.cli import parser  # lazy: see above

        return parser.build_parser
    raise AttributeError(f"module 'figop_opt.cli' has no attribute {name!r}")
