"""The ``figop`` command's entry point: a Ctrl-C while the command line loads is one
line on stderr and exit status 130, as it is while a command runs."""

from __future__ import annotations

import sys

__all__ = ["main"]


def main() -> int:
    """Load :mod:`figop_opt.cli` and run it; 130 on a Ctrl-C while it loads."""
    try:
        from figop_opt.cli import main as run  # late: inside the Ctrl-C guard
    except KeyboardInterrupt:
        print("figop: interrupted", file=sys.stderr)
        return 130
    return run()
