"""Published instance sets: the recipe of each, and the command that makes it again byte
for byte.

A map-derived set is the instances a robot meets in FIG-OP missions: for each seed (and,
for a set made from real maps, each map of ``instances/sources/maps``), a mission (the
package's FIG-GLS planner, the paper's frontloading, the world model of the set's
version: ``-v1`` sets the generators' version-1 worlds, without terrain risk, and
:meth:`WorldParams.version1` (dense roadmap, independent risk noise, free turns);
``-v2`` sets the current default world, the paper's sparse roadmap, STEP-like risk and
a robot that turns), and every
``every``-th planning episode's instance kept, so that the number of clusters spreads from
a few at the start to many later. Each instance records its provenance in ``meta``
(generator or map, package version, seed, mission time) and the manifest its SHA-256. The
same recipe gives the same bytes: the missions are seeded and their planner ends by
itself, not by the clock.

A classic set (:class:`ClassicRecipe`) is a classic OP benchmark of
``instances/sources/op`` converted to the package's JSON format, each instance recording
the source file and its SHA-256.

Certificates (:func:`write_certificates`) are what :func:`figop_opt.orchestration.certify.certify`
finds with the exact portfolio: for each instance the best path, its objective, the
best bound, the certified gap, the solver and its version, in ``solutions.json``; for a
set whose sources publish best known values (``oplib-v2``: EA4OP's), that value and its
source beside them.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from figop_opt import __version__
from figop_opt.evaluate import evaluate
from figop_opt.instance import Instance
from figop_opt.instance_set import MANIFEST, SHIPPED, SOLUTIONS, write_instance_set
from figop_opt.io import atomic_write_text, read_instance, read_oplib_solution
from figop_opt.io.oplib import solution_path
from figop_opt.io.reading import load_json_file, read_bytes
from figop_opt.orchestration.certify import ROWS, certify, summarize
from figop_opt.orchestration.sweep import RowStore
from figop_opt.result import certified_gap
from figop_opt.stop import Deadline
from figop_opt.world.generate import GENERATORS
from figop_opt.world.grid import GridMap
from figop_opt.world.loaders import load_map

__all__ = [
    "RECIPES",
    "map_of",
    "SOLUTIONS",
    "SOURCES",
    "ClassicRecipe",
    "Recipe",
    "build_set",
    "write_certificates",
]

#: The public data the sets are made from (classic OP files, real maps).
SOURCES = SHIPPED / "sources"
#: Cell size (m) the real maps are coarsened to before a mission, as the generators'.
MAP_CELL = 0.2


@dataclass(frozen=True)
class Recipe:
    """How a published set is made.

    Attributes
    ----------
    name
        The set's folder name under ``instances/``.
    world
        A generator of :data:`figop_opt.world.generate.GENERATORS`, or ``"map"`` for
        missions on the real maps in ``maps``.
    seeds
        One mission a seed (the world's and the noise's), on each map for ``"map"``.
    every
        Every how many planning episodes an instance is kept.
    per_mission
        Most instances a mission gives.
    duration
        Mission time (s).
    maps
        For ``world="map"``: ``(file, metres per cell or None for its YAML)`` of each map,
        the file relative to ``instances/sources/maps``.
    version
        The world model: 1 (generators without terrain risk, the former station as
        ``subway``, :meth:`WorldParams.version1`) or 2 (the current defaults).
    """

    name: str
    world: str
    seeds: tuple[int, ...]
    every: int = 20
    per_mission: int = 32
    duration: float = 1800.0
    maps: tuple[tuple[str, float | None], ...] = ()
    version: int = 2

    def __post_init__(self) -> None:
        if self.version not in (1, 2):
            raise ValueError(f"version must be 1 or 2, got {self.version!r}")
        if self.world != "map" and self.world not in GENERATORS:
            raise ValueError(
                f"world must be 'map' or one of {', '.join(GENERATORS)}, got {self.world!r}"
            )
        if (self.world == "map") != bool(self.maps):
            raise ValueError("maps must be given exactly when world is 'map'")


@dataclass(frozen=True)
class ClassicRecipe:
    """A classic OP benchmark converted to the package's format.

    Attributes
    ----------
    name
        The set's folder name under ``instances/``.
    sources
        Glob patterns of the source files, relative to ``instances/sources/op``.
    description
        What the set is and whom to cite.
    best_known
        For OPLib files: the folder of published solutions beside the generations'
        (``"ea4op"``: ``OPLib/ea4op/gen1`` for ``OPLib/gen1``); each instance's
        ``meta`` then records the solution's objective (re-evaluated, without the
        depot's score) as ``best_known``, and its source as ``best_known_by``.
    """

    name: str
    sources: tuple[str, ...]
    description: str
    best_known: str | None = None


_CLASSIC_CITE = "cite the source's paper (instances/sources/op/README.md)"
#: The real building maps of the ``building`` sets (file, metres per cell or None).
_BUILDINGS: tuple[tuple[str, float | None], ...] = (
    ("stage_willow-full.pgm", 0.1),
    ("nav2_depot.yaml", None),
    ("mrpb_shopping_mall.yaml", None),
    ("intel_freiburg_radish.pgm", 0.05),
)


def _map_recipes(version: int) -> tuple[Recipe, ...]:
    """The map-derived sets of one world-model version."""
    return (
        *(Recipe(f"{w}-v{version}", w, (0, 1, 2, 3), version=version) for w in _WORLDS),
        Recipe(f"building-v{version}", "map", (0, 1), maps=_BUILDINGS, version=version),
    )


_WORLDS = ("maze", "subway", "mine", "cave")

#: The published sets, map-derived and classic.
_ALL: tuple[Recipe | ClassicRecipe, ...] = (
    *_map_recipes(1),
    *_map_recipes(2),
    ClassicRecipe(
        "tsiligirides-v1",
        ("Tsiligirides_*/*.txt",),
        "Tsiligirides (1984) sets 1-3, 32, 21 and 33 points, one instance a budget; "
        f"classic OP (F = 1), open path from point 1 to point 2; {_CLASSIC_CITE}",
    ),
    ClassicRecipe(
        "chao-v1",
        ("ChaoSet_*/*.txt",),
        "Chao, Golden and Wasil (1996) sets of 64 and 66 points, one instance a budget; "
        f"classic OP (F = 1), open path from point 1 to point 2; {_CLASSIC_CITE}",
    ),
    ClassicRecipe(
        "oplib-v1",
        ("OPLib/gen*/*.oplib",),
        "OPLib generations 1-3 (Fischetti, Salazar-Gonzalez and Toth 1998) on TSPLIB "
        f"graphs of 48 to 101 nodes at half the TSP budget; closed tours, F = 1; "
        f"{_CLASSIC_CITE}",
    ),
    ClassicRecipe(
        "oplib-v2",
        tuple(f"{folder}/gen*/*.oplib" for folder in ("OPLib", "OPLib-mid", "OPLib-large")),
        "OPLib generations 1-3 (Fischetti, Salazar-Gonzalez and Toth 1998) on every "
        "TSPLIB graph of 48 to 400 nodes, at half the TSP budget; closed tours, F = 1; "
        "meta best_known is EA4OP's published score (Kobeaga, Merino and Lozano 2018) "
        f"without the depot's, a heuristic value; {_CLASSIC_CITE}",
        best_known="ea4op",
    ),
)
RECIPES: dict[str, Recipe | ClassicRecipe] = {r.name: r for r in _ALL}


def _grid(recipe: Recipe, source: str | None, seed: int) -> GridMap:
    if source is None:
        if recipe.version == 1:
            # Version 1's subway is today's station, under its former name.
            world = "station" if recipe.world == "subway" else recipe.world
            return GENERATORS[world](seed, terrain=False)
        return GENERATORS[recipe.world](seed)
    resolution = dict(recipe.maps)[source]
    grid = load_map(SOURCES / "maps" / source, resolution=resolution)
    return grid.coarsened(max(1, round(MAP_CELL / grid.resolution)))


def _snapshots(recipe: Recipe, source: str | None, seed: int) -> list[tuple[str, Instance]]:
    # late: the mission loop imports the solvers, which a set's name does not need
    from figop_opt.world.explorer import WorldParams
    from figop_opt.world.mission import run_mission  # late: keeps --help light
    from figop_opt.world.planners import method_planner  # late: keeps --help light

    grid = _grid(recipe, source, seed)
    # The plan must not depend on the clock: FIG-GLS ends by itself.
    planner = method_planner("gls", seed=seed, stop=Deadline(math.inf))
    out: list[tuple[str, Instance]] = []
    label = recipe.world if source is None else Path(source).stem
    where = {"generator": recipe.world} if source is None else {"map": source}

    def keep(world: Any, inst: Instance, episode: int) -> bool:
        if episode % recipe.every == 0 and inst.n > 1:
            meta = {
                **dict(inst.meta),
                **where,
                "figop_opt_version": __version__,
                "seed": seed,
                "mission_time": round(float(world.time), 3),
                "episode": episode,
                "set": recipe.name,
            }
            out.append((f"{label}-s{seed}-e{episode:04d}", inst.replace(meta=meta)))
        return len(out) >= recipe.per_mission

    params = WorldParams.version1() if recipe.version == 1 else WorldParams()
    run_mission(grid, planner, duration=recipe.duration, seed=seed, on_episode=keep, params=params)
    return out


def _classic(recipe: ClassicRecipe) -> list[tuple[str, Instance]]:
    root = SOURCES / "op"
    files = sorted({f for pattern in recipe.sources for f in root.glob(pattern)})
    if not files:
        raise FileNotFoundError(f"{root}: no file matches {', '.join(recipe.sources)}")
    out = []
    for f in files:
        inst = read_instance(f)
        meta = {
            **dict(inst.meta),
            "source": f.relative_to(SOURCES).as_posix(),
            "source_sha256": hashlib.sha256(read_bytes(f)).hexdigest(),
            "figop_opt_version": __version__,
            "set": recipe.name,
        }
        if recipe.best_known is not None:
            meta.update(_best_known(f, inst, recipe.best_known))
        out.append((f.stem, inst.replace(meta=meta)))
    return out


def _best_known(source: Path, inst: Instance, folder: str) -> dict[str, Any]:
    """The published solution of an OPLib file (``folder`` beside its generation's) as
    meta fields: its objective under the evaluator (the depot's score left out, as in
    every objective) and the file it comes from; none when there is no such file.

    Raises
    ------
    ValueError
        If the solution is not a feasible path of the instance.
    """
    sol = source.parent.parent / folder / source.parent.name / f"{source.stem}.sol"
    if not sol.is_file():
        return {}
    ev = evaluate(inst, solution_path(read_oplib_solution(sol), inst))
    if not ev.feasible:
        raise ValueError(f"{sol}: not a feasible path of {source.name}: {'; '.join(ev.reasons)}")
    return {"best_known": ev.objective, "best_known_by": sol.relative_to(SOURCES).as_posix()}


def build_set(recipe: Recipe | ClassicRecipe | str, out: str | Path) -> Path:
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
    if isinstance(recipe, ClassicRecipe):
        return write_instance_set(
            _classic(recipe), out, name=recipe.name, description=recipe.description
        )
    sources: list[str | None] = [m for m, _ in recipe.maps] if recipe.maps else [None]
    instances = [
        snap for src in sources for seed in recipe.seeds for snap in _snapshots(recipe, src, seed)
    ]
    if recipe.maps:
        where = f"the real maps {', '.join(m for m, _ in recipe.maps)}"
    else:
        where = f"the {recipe.world} generator"
    return write_instance_set(
        instances,
        out,
        name=recipe.name,
        description=(
            f"FIG-OP instances met along FIG-OP missions on {where} "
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
    exact: str | None = "exact",
) -> Path:
    """Certify a set with the exact portfolio (:func:`figop_opt.orchestration.certify.certify`, its
    store in ``work``) and write ``solutions.json`` beside its manifest; with ``exact``
    None nothing is run and the certificates come from the rows already in ``work``."""
    folder = Path(folder)
    certify(folder, list(solvers), out=work, exact=exact, exact_time_limit=exact_time_limit,
            workers=workers, report=False, progress=False)  # fmt: skip
    rows = RowStore(Path(work) / ROWS).rows()
    entries = _entries(folder)
    names = {e["sha256"]: e["file"] for e in entries}
    published = {e["sha256"]: _published(e.get("meta", {})) for e in entries}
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
            "sha256": sha,
            "objective": top["objective"],
            "path": top["path"],
            "bound": bound,
            "gap": certified_gap(top["objective"], bound),
            "proved": inst["proved"],
            "solver": top["solver_name"],
            "solver_version": top["solver_version"],
            "time_limit": top["time_limit"],
            "runtime": top["runtime"],
            **published[sha],
        }
    path = folder / SOLUTIONS
    atomic_write_text(path, json.dumps(solutions, indent=1) + "\n")
    return path


def _published(meta: dict[str, Any]) -> dict[str, Any]:
    """The published value a classic instance's meta records (``best_known`` and its
    source), for its certificate to show beside the package's."""
    return {k: meta[k] for k in ("best_known", "best_known_by") if k in meta}


def _entries(folder: Path) -> list[dict[str, Any]]:
    data = load_json_file(folder / MANIFEST)
    entries: list[dict[str, Any]] = data["instances"]
    return entries


def map_of(instance: Instance) -> GridMap | None:
    """The true map an instance was taken from, made again from its provenance: the
    recipe of its set (``meta["set"]``), or the generator and seed of a ``figop
    generate`` run; None when the provenance cannot make it (a map file not shipped, no
    provenance) or makes a map whose digest is not the instance's ``map_digest``."""
    meta = instance.meta
    digest, seed = meta.get("map_digest"), meta.get("seed")
    if not isinstance(digest, str) or isinstance(seed, bool) or not isinstance(seed, int):
        return None
    candidates: list[Callable[[], GridMap]] = []
    recipe = RECIPES.get(str(meta.get("set")))
    if isinstance(recipe, Recipe):
        source = meta.get("map") if recipe.maps else None
        if source is None or source in dict(recipe.maps):
            candidates.append(lambda: _grid(recipe, source, seed))
    world = meta.get("generator")
    if world in GENERATORS:
        candidates += [
            lambda: GENERATORS[world](seed),
            lambda: GENERATORS[world](seed, terrain=False),
        ]
    for make in candidates:
        try:
            grid = make()
        except (OSError, ValueError):
            continue
        if grid.digest() == digest:
            return grid
    return None
