"""Pictures of instances and paths: ``figop_opt.plot`` and ``figop plot``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from figop_opt.cli import main
from figop_opt.generate import random_euclidean
from figop_opt.io import write_instance
from figop_opt.plot import layout, plot_instance

PNG = b"\x89PNG\r\n\x1a\n"


def test_plot_instance_writes_a_png_with_and_without_a_path(tmp_path: Path) -> None:
    """An instance alone, with a free-end path, and a closed tour without coords."""
    inst = random_euclidean(20, seed=1, budget=150.0)
    for name, path in (("alone.png", None), ("path.png", [0, 4, 7, 2])):
        out = plot_instance(inst, tmp_path / name, path=path)
        assert out.read_bytes()[:8] == PNG
    closed = random_euclidean(12, seed=2, budget=200.0, end_mode="closed").replace(coords=None)
    assert plot_instance(closed, tmp_path / "c.png", path=[0, 3, 5, 0]).read_bytes()[:8] == PNG


def test_layout_without_coords_keeps_euclidean_distances() -> None:
    """Classical scaling of a Euclidean cost matrix gives the points back up to a rigid
    motion: every pairwise distance is kept."""
    inst = random_euclidean(30, seed=4)
    xy = layout(inst.replace(coords=None))
    assert np.allclose(cdist(xy, xy), inst.costs, atol=1e-8)
    assert np.array_equal(layout(inst), np.asarray(inst.coords))


def test_plot_instance_refuses_bad_input(tmp_path: Path) -> None:
    inst = random_euclidean(10, seed=1)
    with pytest.raises(IndexError, match="node 99"):
        plot_instance(inst, tmp_path / "x.png", path=[0, 99])
    with pytest.raises(ValueError, match="png"):
        plot_instance(inst, tmp_path / "x.jpg")
    assert not list(tmp_path.iterdir())


def test_cli_plot_draws_a_result_and_refuses_another_instances(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`figop plot` draws a result's path; a result of another instance, a missing
    result, a bad path or a wrong extension is one line on stderr, exit 2, nothing
    written."""
    inst, other = tmp_path / "i.json", tmp_path / "o.json"
    write_instance(random_euclidean(15, seed=1), inst)
    write_instance(random_euclidean(15, seed=2), other)
    res = tmp_path / "r.json"
    assert main(["solve", str(inst), "--solver", "greedy", "-o", str(res)]) == 0
    out = tmp_path / "p.png"
    assert main(["plot", str(inst), "--result", str(res), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG
    capsys.readouterr()
    bad = [
        (["plot", str(other), "--result", str(res), "--out", str(tmp_path / "b.png")],
         "another instance"),
        (["plot", str(inst), "--result", str(tmp_path / "none.json"),
          "--out", str(tmp_path / "b.png")], "no such file"),
        (["plot", str(inst), "--path", "0,40", "--out", str(tmp_path / "b.png")],
         "= 40 is not a node"),
        (["plot", str(inst), "--path", "0,1,1", "--out", str(tmp_path / "b.png")],
         "--path 0,1,1: node 1 is visited twice"),
        (["plot", str(inst), "--path", "1,2", "--out", str(tmp_path / "b.png")],
         "not at the root 0"),
        (["plot", str(inst), "--path", ",".join(map(str, range(15))),
          "--out", str(tmp_path / "b.png")], "exceeds the budget"),
        (["plot", str(inst), "--out", str(tmp_path / "b.jpg")], ".png"),
        (["plot", str(inst), "--result", str(inst), "--out", str(tmp_path / "b.png")],
         "figop result"),
    ]  # fmt: skip
    for argv, fragment in bad:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert fragment in err and len(err.splitlines()) == 1, err
    assert not list(tmp_path.glob("b.*"))
