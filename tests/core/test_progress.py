"""Progress lines at INFO: on a change, at most one a second, nothing when INFO is off."""

from __future__ import annotations

import logging

import pytest

from figop_opt.progress import Progress


def test_progress_writes_on_change_and_is_rate_limited(caplog: pytest.LogCaptureFixture) -> None:
    log = logging.getLogger("figop_opt.test_progress")
    with caplog.at_level(logging.INFO, logger="figop_opt.test_progress"):
        p = Progress(log, "x", every=3600.0)
        p.update(10.0, 20.0)  # the first line at once
        p.update(11.0)  # within the hour: not written
        assert len(caplog.records) == 1
        assert "objective 10" in caplog.text and "bound 20" in caplog.text
        assert "gap 50.00 %" in caplog.text
        q = Progress(log, "y", every=0.0)
        q.update(5.0)
        q.update(5.0)  # no change: not written
        q.update(6.0, note="round 2")
        lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("y")]
        assert len(lines) == 2 and "(round 2)" in lines[1] and "bound -" in lines[1]


def test_progress_is_silent_below_info(caplog: pytest.LogCaptureFixture) -> None:
    log = logging.getLogger("figop_opt.test_progress_quiet")
    with caplog.at_level(logging.WARNING, logger="figop_opt.test_progress_quiet"):
        p = Progress(log, "z", every=0.0)
        p.update(1.0, 2.0)
    assert not caplog.records and p.objective == 1.0 and p.bound == 2.0


def test_solve_minus_v_shows_progress_and_the_last_line(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:  # type: ignore[no-untyped-def]
    """``figop -v solve``: the solver's lines and the registry's last line with its
    status; ``-vv`` does not let a third party's debug output through."""
    from figop_opt.cli import main
    from figop_opt.generate import random_euclidean
    from figop_opt.io import write_instance

    inst = tmp_path / "i.json"
    write_instance(random_euclidean(10, seed=1), inst)
    root = logging.getLogger()
    handlers = list(root.handlers)
    try:
        for h in handlers:  # main() configures logging afresh each time
            root.removeHandler(h)
        assert main(["-vv", "solve", str(inst), "--solver", "cpsat"]) == 0
    finally:
        for h in list(root.handlers):
            root.removeHandler(h)
        for h in handlers:
            root.addHandler(h)
        logging.getLogger("figop_opt").setLevel(logging.NOTSET)
    err = capsys.readouterr().err
    assert "figop_opt.models.cpsat: cpsat" in err and "(start)" in err
    assert "figop_opt.orchestration.solvers: cpsat" in err and "(optimal)" in err
    assert not [line for line in err.splitlines() if line.startswith("DEBUG pyomo")]
