"""Published instance sets made from simulated maps: the recipe of each, and the command
that makes it again byte for byte.

A set is the instances a robot meets in FIG-OP missions: for each seed, a mission on a
generated world (the package's FIG-GLS planner, the paper's frontloading, the default
world model), and every ``every``-th planning episode's instance kept, so that the
number of clusters spreads from a few at the start to many later. Each instance records
its provenance in ``meta`` (generator, package version, seed, mission time, map) and the
manifest its SHA-256. The same recipe gives the same bytes: the missions are seeded and
their planner ends by itself, not by the clock.

Certificates (:func:`write_certificates`) are what :func:`figop_opt.certify.certify`
finds with the exact portfolio: for each instance the best path, its objective, the
best bound, the certified gap, the solver and its version, in ``solutions.json``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from figop_opt import __version__
from figop_opt.certify import ROWS, certify, summarize
from figop_opt.instance import Instance
from figop_opt.instance_set import MANIFEST, write_instance_set
from figop_opt.io import atomic_write_text
from figop_opt.result import certified_gap
from figop_opt.stop import Deadline
from figop_opt.sweep import RowStore
from figop_opt.world.generate import GENERATORS
from figop_opt.world.mission import run_mission
from figop_opt.world.planners import method_planner

__all__ = ["RECIPES", "SOLUTIONS", "Recipe", "build_set", "write_certificates"]

#: The certificate file of a set.
SOLUTIONS = "solutions.json"


@dataclass(frozen=True)
class Recipe:
    """How a published set is made.

    Attributes
    ----------
    name
        The set's folder name under ``instances/``.
    world
        A generator of :data:`figop_opt.world.generate.GENERATORS`.
    seeds
        One mission a seed (the world's and the noise's).
    every
        Every how many planning episodes an instance is kept.
    per_mission
        Most instances a mission gives.
    duration
        Mission time (s).
    """

    name: str
    world: str
    seeds: tuple[int, ...]
    every: int = 20
    per_mission: int = 32
    duration: float = 1800.0

    def __post_init__(self) -> None:
        if self.world not in GENERATORS:
            raise ValueError(f"world must be one of {', '.join(GENERATORS)}, got {self.world!r}")


#: The published map-derived sets.
RECIPES: dict[str, Recipe] = {
    r.name: r
    for r in (
        Recipe("maze-v1", "maze", (0, 1, 2, 3)),
        Recipe("subway-v1", "subway", (0, 1, 2, 3)),
        Recipe("mine-v1", "mine", (0, 1, 2, 3)),
        Recipe("cave-v1", "cave", (0, 1, 2, 3)),
    )
}


def _snapshots(recipe: Recipe, seed: int) -> list[tuple[str, Instance]]:
    grid = GENERATORS[recipe.world](seed)
    # The plan must not depend on the clock: FIG-GLS ends by itself.
    planner = method_planner("gls", seed=seed, stop=Deadline(math.inf))
    out: list[tuple[str, Instance]] = []

    def keep(world: Any, inst: Instance, episode: int) -> bool:
        if episode % recipe.every == 0 and inst.n > 1:
            meta = {
                **dict(inst.meta),
                "generator": recipe.world,
                "figop_opt_version": __version__,
                "seed": seed,
                "mission_time": round(float(world.time), 3),
                "episode": episode,
                "set": recipe.name,
            }
            out.append((f"{recipe.world}-s{seed}-e{episode:04d}", inst.replace(meta=meta)))
        return len(out) >= recipe.per_mission

    run_mission(grid, planner, duration=recipe.duration, seed=seed, on_episode=keep)
    return out


def build_set(recipe: Recipe | str, out: str | Path) -> Path:
    """Make a published set (its instances and manifest) in ``out``; the manifest's path.

    Raises
    ------
    ValueError
        For an unknown recipe name.
    """
    if isinstance(recipe, str):
        if recipe not in RECIPES:
            raise ValueError(f"set must be one of {', '.join(RECIPES)}, got {recipe!r}")
        recipe = RECIPES[recipe]
    instances = [snap for seed in recipe.seeds for snap in _snapshots(recipe, seed)]
    return write_instance_set(
        instances,
        out,
        name=recipe.name,
        description=(
            f"FIG-OP instances met along FIG-OP missions on the {recipe.world} generator "
            f"(seeds {', '.join(map(str, recipe.seeds))}; {recipe.duration:g} s; one "
            f"every {recipe.every} planning episodes, at most {recipe.per_mission} a mission)"
        ),
    )


def write_certificates(
    folder: str | Path,
    *,
    work: str | Path,
    exact_time_limit: float | None = None,
    workers: int | None = None,
    solvers: Sequence[str] = (),
) -> Path:
    """Certify a set with the exact portfolio (:func:`figop_opt.certify.certify`, its
    store in ``work``) and write ``solutions.json`` beside its manifest."""
    folder = Path(folder)
    certify(folder, list(solvers), out=work, exact_time_limit=exact_time_limit,
            workers=workers, report=False, progress=False)  # fmt: skip
    rows = RowStore(Path(work) / ROWS).rows()
    names = {e["sha256"]: e["file"] for e in _entries(folder)}
    summary = summarize([r for r in rows if r["sha256"] in names])
    best: dict[str, dict[str, Any]] = {}
    for r in rows:
        if r["sha256"] not in names or r["objective"] is None:
            continue
        cur = best.get(r["sha256"])
        if cur is None or r["objective"] > cur["objective"]:
            best[r["sha256"]] = r
    solutions = {}
    for sha, name in sorted(names.items(), key=lambda kv: kv[1]):
        inst = summary.instances.get(sha)
        top = best.get(sha)
        if inst is None or top is None:
            continue
        bound = inst["best_bound"]
        solutions[name] = {
            "objective": top["objective"],
            "path": top["path"],
            "bound": bound,
            "gap": certified_gap(top["objective"], bound),
            "proved": inst["proved"],
            "solver": top["solver_name"],
            "solver_version": top["solver_version"],
            "time_limit": top["time_limit"],
            "runtime": top["runtime"],
        }
    path = folder / SOLUTIONS
    atomic_write_text(path, json.dumps(solutions, indent=1) + "\n")
    return path


def _entries(folder: Path) -> list[dict[str, Any]]:
    data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    entries: list[dict[str, Any]] = data["instances"]
    return entries
