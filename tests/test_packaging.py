"""Packaging: ``pip install .`` and ``pip install -e .`` give the same imports, all under
the ``figop_opt`` namespace, with no top-level ``models`` or ``heuristics`` package."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROJECT_FILES = ["pyproject.toml", "README.md", "figop_opt", "models", "heuristics", "instances"]

CHECK = r"""
import importlib, importlib.util, json
import figop_opt, figop_opt.models, figop_opt.models.dp, figop_opt.heuristics, figop_opt.io
from figop_opt.io import schema
out = {
    "figop_opt": figop_opt.__file__,
    "models": figop_opt.models.__file__,
    "dp": figop_opt.models.dp.__file__,
    "heuristics": figop_opt.heuristics.__file__,
    "top_models": importlib.util.find_spec("models") is not None,
    "top_heuristics": importlib.util.find_spec("heuristics") is not None,
    "schema": schema("instance")["title"],
    "typed": importlib.resources.files("figop_opt").joinpath("py.typed").is_file(),
}
from figop_opt.instance_set import SHIPPED, load
out["shipped"] = str(SHIPPED)
out["sets"] = {name: len(load(name)) for name in ("maze-v1", "maze-v2", "chao-v1", "random-v1")}
out["manifests"] = len(list(SHIPPED.glob("*/manifest.json")))
out["sources"] = len(list((SHIPPED / "sources").rglob("*.*")))
print(json.dumps(out))
"""


def _venv(tmp: Path) -> tuple[Path, Path]:
    """A copy of the project and a fresh environment that sees this one's packages
    (numpy, pip, setuptools, ...) but not its figop_opt; (source, python)."""
    src = tmp / "src"
    src.mkdir()
    for name in PROJECT_FILES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(
                path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
            )
        else:
            shutil.copy2(path, src / name)
    env_dir = tmp / "venv"
    venv.create(env_dir, system_site_packages=False, with_pip=False)
    py = env_dir / "bin" / "python"
    # The new environment sees this one's packages (numpy, pip, setuptools, ...) through a
    # .pth line; .pth files inside those directories are not run, so this environment's
    # own install of figop_opt (an editable finder, say) cannot leak into the check.
    here = {
        sysconfig.get_paths()["purelib"],
        sysconfig.get_paths()["platlib"],
        *site.getsitepackages(),
    }
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(purelib, "_outer_env.pth").write_text("\n".join(sorted(here)) + "\n")
    return src, py


def _pip(py: Path, *args: str, cwd: Path) -> None:
    cmd = [str(py), "-m", "pip", "install", "--no-deps", "--no-build-isolation", "-q", *args]
    subprocess.run(cmd, check=True, cwd=cwd, capture_output=True)


def _check(py: Path, cwd: Path, env: dict[str, str] | None = None) -> dict[str, object]:
    proc = subprocess.run(
        [str(py), "-I", "-c", CHECK], check=True, cwd=cwd, capture_output=True, text=True,
        env=env,
    )  # fmt: skip
    data: dict[str, object] = json.loads(proc.stdout)
    return data


def _install(tmp: Path, editable: bool) -> dict[str, object]:
    src, py = _venv(tmp)
    env_dir = py.parent.parent
    _pip(py, *(["-e", str(src)] if editable else [str(src)]), cwd=tmp)
    data = _check(py, tmp)
    data["src"] = str(src)
    data["site"] = str(env_dir)
    return data


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="venv layout differs")
@pytest.mark.parametrize("editable", [False, True], ids=["regular", "editable"])
def test_install_gives_figop_opt_namespace_only(tmp_path: Path, editable: bool) -> None:
    """Both install modes import figop_opt.models and figop_opt.heuristics from the
    project's models/ and heuristics/, ship the schema, py.typed and the published
    instance sets with their sources, and expose no top-level models or heuristics."""
    info = _install(tmp_path, editable)
    assert info["top_models"] is False and info["top_heuristics"] is False
    assert info["schema"] == "figop-opt instance, version 1" and info["typed"] is True
    base = str(info["src"]) if editable else str(info["site"])
    for key in ("figop_opt", "models", "dp", "heuristics", "shipped"):
        assert str(info[key]).startswith(base), (key, info[key], base)
    # The published sets and their sources install with the package (no clone needed).
    assert info["sets"] == {"maze-v1": 128, "maze-v2": 128, "chao-v1": 40, "random-v1": 66}
    assert info["manifests"] == len(list((ROOT / "instances").glob("*/manifest.json")))
    assert info["sources"] == len(list((ROOT / "instances" / "sources").rglob("*.*")))
    assert str(info["models"]).endswith(("models/__init__.py", "figop_opt/models/__init__.py"))
    if editable:
        assert str(info["dp"]) == str(Path(str(info["src"])) / "models" / "dp.py")
    else:
        assert "site-packages/figop_opt/models/dp.py" in str(info["dp"])


ROOT_IMPORT = r"""
import json, figop_opt, figop_opt.models.dp, figop_opt.heuristics.gls
print(json.dumps([figop_opt.__file__, figop_opt.models.dp.__file__,
                  figop_opt.heuristics.gls.__file__]))
"""


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="venv layout differs")
def test_python_started_in_the_clone_root_imports_the_subpackages(tmp_path: Path) -> None:
    """After ``pip install .``, Python started in the checkout's root imports the local
    ``figop_opt/`` folder; its ``models`` and ``heuristics`` come from the checkout too
    (not a ModuleNotFoundError, not the installed copy mixed in)."""
    src, py = _venv(tmp_path)
    _pip(py, str(src), cwd=tmp_path)
    proc = subprocess.run(
        [str(py), "-c", ROOT_IMPORT], check=True, cwd=src, capture_output=True, text=True
    )
    core, dp, gls = json.loads(proc.stdout)
    assert core == str(src / "figop_opt" / "__init__.py")
    assert dp == str(src / "models" / "dp.py") and gls == str(src / "heuristics" / "gls.py")


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="venv layout differs")
def test_a_checkout_on_the_path_keeps_its_own_subpackages(tmp_path: Path) -> None:
    """With an editable install of one checkout, a second checkout put first on the
    path (PYTHONPATH) imports its own ``models`` and ``heuristics``, not the installed
    checkout's: two versions are never mixed."""
    src, py = _venv(tmp_path)
    _pip(py, "-e", str(src), cwd=tmp_path)
    other = tmp_path / "other"
    shutil.copytree(src, other, ignore=shutil.ignore_patterns("*.egg-info", "build"))
    proc = subprocess.run(
        [str(py), "-c", ROOT_IMPORT], check=True, cwd=tmp_path, capture_output=True, text=True,
        env={"PATH": os.environ.get("PATH", ""), "PYTHONPATH": str(other)},
    )  # fmt: skip
    core, dp, gls = json.loads(proc.stdout)
    assert core == str(other / "figop_opt" / "__init__.py")
    assert dp == str(other / "models" / "dp.py") and gls == str(other / "heuristics" / "gls.py")


COMPILE = r"""
import numpy as np
from figop_opt.heuristics import _kernels
assert _kernels.is_metric(np.zeros((3, 3)), np.zeros(5, dtype=np.int64))  # compiled, cached
print(_kernels.cache_dir())
"""


@pytest.mark.slow
@pytest.mark.skipif(sys.platform == "win32", reason="venv layout differs")
def test_readme_installs_in_order_leave_no_residue(tmp_path: Path) -> None:
    """The README's two set-up commands in order in one environment: ``pip install .``,
    a compiled kernel (numba caches it), then ``pip install -e .``.  The cache goes to a
    per-user folder, never into the installed package, so the uninstall that the
    editable install makes leaves no folder behind to shadow it."""
    src, py = _venv(tmp_path)
    env = {"PATH": os.environ.get("PATH", ""), "HOME": str(tmp_path / "home"),
           "XDG_CACHE_HOME": str(tmp_path / "cache")}  # fmt: skip
    _pip(py, str(src), cwd=tmp_path)
    proc = subprocess.run(
        [str(py), "-I", "-c", COMPILE], check=True, cwd=tmp_path, capture_output=True,
        text=True, env=env,
    )  # fmt: skip
    assert proc.stdout.strip() == str(tmp_path / "cache" / "figop-opt" / "numba")
    assert any((tmp_path / "cache").rglob("*.nbi")), "numba wrote no cache where expected"
    site_dir = Path(str(_check(py, tmp_path, env)["figop_opt"])).parent
    assert not list(site_dir.rglob("*.nbi")) and not list(site_dir.rglob("*.nbc"))
    _pip(py, "-e", str(src), cwd=tmp_path)
    assert not site_dir.exists(), sorted(str(p) for p in site_dir.rglob("*"))
    info = _check(py, tmp_path, env)
    assert str(info["dp"]) == str(src / "models" / "dp.py")
