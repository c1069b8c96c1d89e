"""Argument checks every solver shares, exact or heuristic (kept free of solver imports)."""

from __future__ import annotations

import numpy as np

from figop_opt._values import finite, short_repr
from figop_opt.instance import Instance

__all__ = ["check_instance_and_time_limit", "finite", "short_repr"]


def check_instance_and_time_limit(instance: object, time_limit: object) -> None:
    """Validate ``instance`` and ``time_limit`` (None or seconds >= 0).

    Raises
    ------
    TypeError, ValueError
        Naming the argument and the value.
    """
    if not isinstance(instance, Instance):
        raise TypeError(f"instance must be an Instance, got {type(instance).__name__}")
    if time_limit is not None:
        if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)):
            raise TypeError(f"time_limit must be a number of seconds, got {time_limit!r}")
        if not (time_limit >= 0 and finite(time_limit)):
            raise ValueError(
                f"time_limit must be >= 0 seconds and finite, got {short_repr(time_limit)}"
            )


#: Most nodes an instance is built with from coordinates or a generator: its cost
#: matrix alone is then 800 MB (float64), and the distance computation twice that.
MAX_NODES = 10_000


def check_node_count(n: int, what: str) -> None:
    """Refuse ``n`` nodes above :data:`MAX_NODES` before a cost matrix is allocated,
    naming what asked for them, the count and the cap.

    Raises
    ------
    ValueError
        Above the cap.
    """
    if n > MAX_NODES:
        size = 8 * n * n / 2**30
        raise ValueError(
            f"{what}: {n} nodes need a {size:.3g} GiB cost matrix; at most {MAX_NODES} "
            "nodes are supported"
        )


def check_seed(seed: object) -> None:
    """A solver's ``seed``: an int >= 0 (``bool`` refused).

    Raises
    ------
    TypeError, ValueError
        Naming the argument and the value.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed!r}")
