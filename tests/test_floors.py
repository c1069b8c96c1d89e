"""The floor plan: each floor of the package imports only from the floors below it.

From the bottom: the core (instance, frontloading, evaluator, result, statistics,
stopping criteria, parameters, generators, file formats), the heuristics, the exact
models, the orchestration (``figop_opt/orchestration/``: the solver registry, the
planning helper, the sweeps and certification; and the world model with its missions and
studies), and the command line (``figop_opt/cli/``). The folders show the floors. Each
floor is imported in a fresh interpreter in which every module of the floors above
raises ImportError; and no module imports inside a function except where a comment says
why (an optional or heavy dependency, a deprecated name).
"""

from __future__ import annotations

import ast
import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

from figop_opt.orchestration.solvers import SOLVERS

ROOT = Path(__file__).resolve().parent.parent

#: The floors, bottom first: the modules (or packages) of each.
FLOORS: list[tuple[str, list[str]]] = [
    (
        "core",
        [
            "figop_opt",
            "figop_opt._checks",
            "figop_opt._random",
            "figop_opt.evaluate",
            "figop_opt.frontload",
            "figop_opt.generate",
            "figop_opt.instance",
            "figop_opt.instance_set",
            "figop_opt.interrupts",
            "figop_opt.io",
            "figop_opt.params",
            "figop_opt.plot",
            "figop_opt.progress",
            "figop_opt.provenance",
            "figop_opt.result",
            "figop_opt.stats",
            "figop_opt.stop",
            "figop_opt.threads",
        ],
    ),
    ("heuristics", ["figop_opt.heuristics"]),
    ("models", ["figop_opt.models"]),
    (
        "orchestration",
        [
            "figop_opt.orchestration",
            "figop_opt.world",
            # The shorter public paths of the orchestration modules (re-exports).
            "figop_opt.certify",
            "figop_opt.planning",
            "figop_opt.solvers",
            "figop_opt.sweep",
        ],
    ),
    ("cli", ["figop_opt.cli"]),
]

PROBE = r"""
import importlib, importlib.abc, json, pkgutil, sys

above, here = json.loads(sys.argv[1]), json.loads(sys.argv[2])


class Forbidden(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if any(name == m or name.startswith(m + ".") for m in above):
            raise ImportError(f"{name} is on a floor above")
        return None


sys.meta_path.insert(0, Forbidden())
done = []
for name in here:
    mod = importlib.import_module(name)
    done.append(name)
    for info in pkgutil.walk_packages(getattr(mod, "__path__", []), name + "."):
        if info.name.endswith(".__main__"):  # runs the command line
            continue
        if not any(info.name == m or info.name.startswith(m + ".") for m in above):
            importlib.import_module(info.name)
            done.append(info.name)
print(json.dumps(done))
"""


def _below_and_above(k: int) -> tuple[list[str], list[str]]:
    above = [m for _, mods in FLOORS[k + 1 :] for m in mods]
    return above, FLOORS[k][1]


@pytest.mark.parametrize("k", range(len(FLOORS)), ids=[name for name, _ in FLOORS])
def test_each_floor_imports_without_the_floors_above(k: int) -> None:
    above, here = _below_and_above(k)
    # The core package is the parent of every floor: only its own modules are "here".
    if k == 0:
        above = [*above, "figop_opt.heuristics", "figop_opt.models"]
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(above), json.dumps(here)],
        capture_output=True, text=True, check=False, cwd=ROOT.parent,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert len(json.loads(proc.stdout)) >= len(here)


def _modules() -> list[Path]:
    return sorted(
        p for base in ("figop_opt", "models", "heuristics") for p in (ROOT / base).rglob("*.py")
    )


def test_every_floor_lists_every_module() -> None:
    """A new module is placed on a floor: each one lies under a floor's module."""
    names = {m for _, mods in FLOORS for m in mods}
    for path in _modules():
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[0] in ("models", "heuristics"):
            parts.insert(0, "figop_opt")
        if parts[-1] == "__init__":
            parts.pop()
        dotted = ".".join(parts)
        owners = [m for m in names if dotted == m or dotted.startswith(m + ".")]
        assert owners, f"{rel} is on no floor"


def test_no_late_import_without_a_reason() -> None:
    """An import inside a function carries a comment (on its line or the one above)
    saying why: an optional or heavy dependency, or a deprecated name."""
    bare = []
    for path in _modules():
        lines = path.read_text(encoding="utf-8").splitlines()
        for node in ast.walk(ast.parse("\n".join(lines))):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    line, before = lines[sub.lineno - 1], lines[sub.lineno - 2]
                    if "#" not in line and not before.strip().startswith("#"):
                        bare.append(f"{path.relative_to(ROOT)}:{sub.lineno}: {line.strip()}")
    assert not bare, "\n".join(bare)


def test_every_registered_solver_follows_the_one_contract() -> None:
    """``solve(instance, *, stop, time_limit, seed, initial, params) -> Result`` for
    every solver of the registry (heuristics may add ``max_iterations``)."""
    import importlib

    for name, info in SOLVERS.items():
        fn = importlib.import_module(info.module).solve
        sig = inspect.signature(fn)
        params = list(sig.parameters.values())
        assert params[0].name == "instance", name
        keyword = {p.name: p for p in params[1:]}
        for arg in ("stop", "time_limit", "seed", "initial", "params"):
            assert arg in keyword, (name, arg)
            assert keyword[arg].kind is inspect.Parameter.KEYWORD_ONLY, (name, arg)
        assert keyword["stop"].default is None and keyword["time_limit"].default is None, name
        assert keyword["seed"].default == 0 and keyword["params"].default is None, name
        assert set(keyword) <= {"stop", "time_limit", "seed", "initial", "params", "max_iterations"}


#: The folder of each floor's modules; the core is the top of ``figop_opt/`` and its io.
FOLDERS = {
    "core": ("figop_opt", "figop_opt/io", "figop_opt/schemas"),
    "heuristics": ("heuristics", "heuristics/_kernels"),
    "models": ("models",),
    "orchestration": ("figop_opt/orchestration", "figop_opt/world"),
    "cli": ("figop_opt/cli",),
}

#: The shorter public paths of the orchestration modules, kept in the core's folder.
SHORT_PATHS = ("certify", "planning", "solvers", "sweep")


def test_the_folders_show_the_floors() -> None:
    """Every module sits in its floor's folder, but for the short public paths."""
    floor_of = {m: name for name, mods in FLOORS for m in mods if m != "figop_opt"}
    for path in _modules():
        rel = path.relative_to(ROOT)
        folder = rel.parent.as_posix()
        if folder == "figop_opt" and path.stem in SHORT_PATHS:
            continue
        parts = list(rel.with_suffix("").parts)
        if parts[0] in ("models", "heuristics"):
            parts.insert(0, "figop_opt")
        dotted = ".".join(p for p in parts if p != "__init__")
        owners = [f for m, f in floor_of.items() if dotted == m or dotted.startswith(m + ".")]
        floor = owners[0] if owners else "core"
        assert folder in FOLDERS[floor], f"{rel} is on the {floor} floor, outside its folder"


@pytest.mark.parametrize("name", SHORT_PATHS)
def test_a_short_path_is_the_orchestration_module(name: str) -> None:
    """``figop_opt.<name>`` re-exports every public name of its orchestration module."""
    import importlib  # late: each parameter imports its own pair

    short = importlib.import_module(f"figop_opt.{name}")
    home = importlib.import_module(f"figop_opt.orchestration.{name}")
    assert short.__all__ == home.__all__
    for attr in home.__all__:
        assert getattr(short, attr) is getattr(home, attr), attr
    text = (ROOT / "figop_opt" / f"{name}.py").read_text(encoding="utf-8")
    body = [n for n in ast.parse(text).body if not isinstance(n, ast.Expr)]
    assert all(isinstance(n, ast.ImportFrom) for n in body), "a short path only re-exports"
