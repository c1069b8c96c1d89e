"""Where a result comes from: the instance, the solver and its arguments, the machine.

Every solve through the registry
(:class:`figop_opt.orchestration.solvers.SolverInfo`) records this in
:attr:`figop_opt.result.Result.provenance`, so that a result file says what produced it:

- ``instance``: the instance's digest (:func:`instance_digest`: SHA-256 over its arrays
  and fields, the same whatever file format it was read from), ``n``, its end mode and
  ``F``; the command line adds the file's name and SHA-256;
- ``solver``, ``seed``, ``time_limit``, ``max_iterations``, ``params`` (as given) and
  ``threads`` (:func:`figop_opt.threads.threads`);
- ``machine``: platform, processor, cores, Python;
- ``versions``: figop-opt and the solver stack (numpy, scipy, numba, Pyomo, HiGHS,
  OR-Tools), each as installed, or None when it is not.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
from functools import cache
from importlib import metadata
from typing import Any

import numpy as np

from figop_opt.instance import Instance
from figop_opt.threads import threads

__all__ = ["instance_digest", "machine", "provenance", "versions"]

#: The distributions whose versions a result records.
STACK = ("figop-opt", "numpy", "scipy", "numba", "pyomo", "highspy", "ortools")


def instance_digest(instance: Instance) -> str:
    """SHA-256 of an instance's contents (costs, rewards, budget, root, end, end mode,
    ``F``), independent of the file it came from and of its names and metadata."""
    h = hashlib.sha256()
    for arr in (instance.costs, instance.rewards):
        a = np.ascontiguousarray(arr, dtype="<f8")
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    f = instance.frontload.to_dict()
    fields = (instance.budget, instance.root, instance.end, instance.end_mode, sorted(f.items()))
    h.update(repr(fields).encode())
    return h.hexdigest()


@cache
def machine() -> dict[str, Any]:
    """The platform, processor, cores and Python of this machine."""
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
    }


@cache
def versions() -> dict[str, str | None]:
    """The installed version of each distribution of :data:`STACK` (None if absent)."""
    out: dict[str, str | None] = {}
    for name in STACK:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def provenance(instance: Instance, solver: str, **arguments: Any) -> dict[str, Any]:
    """The provenance record of a solve of ``instance`` by ``solver`` with ``arguments``
    (those given to ``solve``; parameters that are not JSON become their ``repr``)."""
    args = {k: v for k, v in arguments.items() if k not in ("stop", "initial")}
    params = args.pop("params", None)
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        params = dataclasses.asdict(params)
    record: dict[str, Any] = {
        "instance": {
            "digest": instance_digest(instance),
            "n": instance.n,
            "end_mode": instance.end_mode,
            "frontload": instance.frontload.to_dict(),
        },
        "solver": solver,
        "seed": _json(args.pop("seed", 0)),
        "time_limit": _json(args.pop("time_limit", None)),
        "max_iterations": _json(args.pop("max_iterations", None)),
        "params": _json(params),
        "threads": threads(),
        "initial": "initial" in arguments and arguments["initial"] is not None,
        "stop": None if arguments.get("stop") is None else repr(arguments["stop"]),
        "machine": machine(),
        "versions": versions(),
    }
    if args:
        record["arguments"] = {k: _json(v) for k, v in args.items()}
    return record


def _json(value: Any) -> Any:
    """``value`` if JSON can hold it (finite numbers), else its ``repr``."""
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError):
        return repr(value)
    return value
