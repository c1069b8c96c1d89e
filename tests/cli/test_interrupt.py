"""A Ctrl-C while the command line loads: one line on stderr, exit status 130.

The command runs in a child process that marks a file once the package itself is
imported (before that, about 0.1 s, the interpreter starts and imports ``figop_opt``,
whose ``__init__`` loads nothing heavy); SIGINT then comes at delays within the loading
of the command line (over a second: numpy, scipy, Pyomo). Later, a solver that installs
its own SIGINT handler (HiGHS, CP-SAT) may take the Ctrl-C for itself: one interrupted
status from every solver is still to be built (the newcomer issue).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CHILD = """
import sys
from figop_opt._entry import main
open(sys.argv[1], "w").close()
sys.argv = ["figop", "demo"]
sys.exit(main())
"""


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process is POSIX")
@pytest.mark.parametrize("delay", [0.0, 0.02, 0.1, 0.3])
def test_ctrl_c_is_one_line_and_exit_130(delay: float, tmp_path: Path) -> None:
    marker = tmp_path / "started"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(marker)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    deadline = time.monotonic() + 120
    while not marker.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(delay)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 130, err.decode()
    assert err.decode().splitlines() == ["figop: interrupted"]
