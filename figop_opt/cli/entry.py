"""The ``figop`` command's entry point: a Ctrl-C while the command line loads is one
line on stderr and exit status 130, as it is while a command runs."""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any

__all__ = ["main"]


def main() -> int:
    """Load :mod:`figop_opt.cli` and run it; 130 on a Ctrl-C while it loads.

    While the command line loads, a Ctrl-C is only noted, and acted on once the
    imports are over: raised inside an extension module's import, the interrupt
    would come out as that module's ``ImportError`` (numpy's does this).  A SIGINT
    that is ignored (a background job's) stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        from figop_opt.cli.commands import main as run  # no signal handler outside the main thread

        return run()
    seen: list[int] = []
    previous: Any = signal.SIG_IGN
    try:
        previous = signal.getsignal(signal.SIGINT)
        if previous is not signal.SIG_IGN:
            signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))
        from figop_opt.cli.commands import main as run  # late: inside the Ctrl-C guard
    except KeyboardInterrupt:  # before the handler was in place
        seen.append(signal.SIGINT)
    except Exception:
        if not seen:
            raise
    finally:
        if previous is not signal.SIG_IGN:
            # None: a handler not set from Python; the interpreter's own then.
            signal.signal(
                signal.SIGINT, signal.default_int_handler if previous is None else previous
            )
    if seen:
        print("figop: interrupted", file=sys.stderr)
        return 130
    return run()
