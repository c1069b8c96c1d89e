"""Compiled (numba) move kernels of FIG-GLS.

A solution is ``seq[0:k]``: the visited nodes in order, without the root and without
the path's *tail* (the fixed end, or the root again for a closed tour; none for a free
end).  Every move builds a candidate in a scratch buffer and evaluates it from the first
position it changes, starting from the prefix arrays of the current solution
(``arr[i]``: arrival cost at ``seq[i]``; ``objp[i]``: objective collected up to and
including ``seq[i]``), so a move costs the length of the changed suffix, not the path.

Problem data are passed as one tuple ``D`` (:data:`DATA`): ``C`` (costs), ``R``
(rewards), ``pen`` (the guided local search penalty of each node, in objective units),
``par`` (float parameters, see :data:`PAR`) and ``ip`` (integer parameters, see
:data:`IP`).  Arrival costs are summed
in path order, as the evaluator sums them, so a candidate accepted here has the
evaluator's total cost; the driver still re-evaluates the final path.  Insert and
Replace score most candidates from the delay the move gives the later nodes
(:func:`shift_prepare`), to rounding the same objective; a candidate within
:data:`FULL_SUM_MARGIN` of the budget is summed in full, so feasibility is always
decided by the sum in path order.

The kernels are grouped by family, a module each: :mod:`.layout` (the arguments'
layouts), :mod:`.evaluate`, :mod:`.order` (2-opt, or-opt, the Swaps), :mod:`.insert`
(Insert and Replace), :mod:`.compound` (the refill, the flip, Squeeze, Insert-repair)
and :mod:`.search` (penalties and the local search that runs the moves); this package
re-exports them all.  numba checks a cached kernel against its own source file only,
so a kernel cached in one module would not be recompiled when a kernel it calls, in
another module, changed, and a stale cache gives wrong moves silently.  So the cache
folder is named by a hash of every module's source (:func:`source_key`): a change to
any of them compiles all of them afresh.

Acceptance is lexicographic: a candidate is better when its (augmented) objective is
higher by more than ``EPS`` relative, or no lower and its total cost lower.  The order
is transitive, so a move procedure cannot cycle; a tie that allowed a loss within
``EPS`` let two moves trade a hair of objective for cost and back until their move cap.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from pathlib import Path
from typing import Any

from numba.core import config as numba_config

#: numba's run-time configuration (untyped).
_CONFIG: Any = numba_config

#: The modules of the kernels, in the order they import each other.
MODULES = ("layout", "evaluate", "order", "insert", "compound", "search")


def cache_dir() -> str:
    """Where numba caches these kernels: ``NUMBA_CACHE_DIR`` when it is set, else
    ``$XDG_CACHE_HOME/figop-opt/numba`` (``~/.cache/figop-opt/numba``); each version of
    the kernels' source in a folder of its own below it (:func:`kernel_cache`).

    Not numba's default, ``__pycache__`` beside the source: that puts files pip does not
    know of into the installed package, and an uninstall leaves the folder behind, where
    it then shadows a later install of the package as an empty namespace package.
    """
    if _NUMBA_CACHE_DIR:
        return str(_NUMBA_CACHE_DIR)
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except RuntimeError:  # no home directory
            base = tempfile.gettempdir()
    return str(Path(base) / "figop-opt" / "numba")


@functools.cache
def source_key() -> str:
    """A hash of the source of every kernel module (read once a process)."""
    digest = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in ("__init__", *MODULES):
        digest.update(name.encode())
        digest.update((here / f"{name}.py").read_bytes())
    return digest.hexdigest()[:16]


def kernel_cache() -> Path:
    """The folder numba caches this version of the kernels in, named by
    :func:`source_key`.  Folders of earlier versions stay (a few megabytes each) for
    other installs that may still use them."""
    return Path(cache_dir()) / f"kernels-{source_key()}"


# numba picks a function's cache locator when it is decorated, so the cache folder is set
# for the decorators of this package's modules only, and restored after them.
_NUMBA_CACHE_DIR = _CONFIG.CACHE_DIR
_CONFIG.CACHE_DIR = str(kernel_cache())
try:
    from figop_opt.heuristics._kernels.compound import (
        cannot_win,
        direct_reward,
        flip_build,
        flip_refill,
        insert_repair,
        losing_bound,
        refill,
        refill_bound,
        refill_in,
        squeeze,
    )
    from figop_opt.heuristics._kernels.evaluate import (
        arc_in,
        arc_sums,
        better,
        eval_from,
        fval,
        greater,
        halted,
        is_metric,
        least_added,
        lesser,
        link,
        mark_used,
        penalty_of,
        powa,
        prefix,
        shift_prepare,
        shifted_sum,
    )
    from figop_opt.heuristics._kernels.insert import (
        insert,
        insert_from,
        put_in,
        replace,
        replace_in,
        replaced,
        replaced_in_full,
        without,
    )
    from figop_opt.heuristics._kernels.layout import (
        B_COST,
        B_LENGTH,
        B_OBJECTIVE,
        BACKWARD_SWAP,
        BEST,
        BUF,
        CONSTANT,
        CONVERGED,
        DATA,
        EPS,
        EXPONENTIAL,
        FLIP,
        FULL_SUM_MARGIN,
        GRANULAR_LENGTH,
        I_HALT,
        I_KIND,
        I_METRIC,
        I_ROOT,
        I_TAIL,
        INFO,
        INSERT,
        IP,
        LOGISTIC,
        MOVES,
        NARROW,
        OR_OPT,
        P_ALPHA,
        P_F0,
        P_F1,
        P_F2,
        P_LIMIT,
        P_REFILL_REACH,
        P_REFILL_TAIL,
        P_TAIL_REWARD,
        PAR,
        REFILL,
        REPAIR,
        REPLACE,
        SETTINGS,
        SHIFT_EXP,
        SQUEEZE,
        SWAP,
        TWO_OPT,
    )
    from figop_opt.heuristics._kernels.order import (
        or_opt,
        order_moves,
        swap,
        swap_delta,
        two_opt,
    )
    from figop_opt.heuristics._kernels.search import (
        local_search,
        narrowable,
        penalty_node,
    )
finally:
    _CONFIG.CACHE_DIR = _NUMBA_CACHE_DIR

__all__ = [
    "MODULES",
    "cache_dir",
    "kernel_cache",
    "source_key",
    "PAR",
    "P_F0",
    "P_F1",
    "P_F2",
    "P_LIMIT",
    "P_TAIL_REWARD",
    "P_ALPHA",
    "P_REFILL_TAIL",
    "P_REFILL_REACH",
    "IP",
    "I_KIND",
    "I_ROOT",
    "I_TAIL",
    "I_METRIC",
    "I_HALT",
    "CONSTANT",
    "LOGISTIC",
    "EXPONENTIAL",
    "INFO",
    "B_OBJECTIVE",
    "B_LENGTH",
    "B_COST",
    "MOVES",
    "TWO_OPT",
    "OR_OPT",
    "SWAP",
    "BACKWARD_SWAP",
    "INSERT",
    "REPLACE",
    "REFILL",
    "SQUEEZE",
    "REPAIR",
    "FLIP",
    "DATA",
    "BUF",
    "SETTINGS",
    "BEST",
    "NARROW",
    "CONVERGED",
    "EPS",
    "FULL_SUM_MARGIN",
    "GRANULAR_LENGTH",
    "SHIFT_EXP",
    "fval",
    "lesser",
    "greater",
    "halted",
    "prefix",
    "eval_from",
    "better",
    "arc_sums",
    "link",
    "arc_in",
    "is_metric",
    "shift_prepare",
    "shifted_sum",
    "powa",
    "least_added",
    "penalty_of",
    "mark_used",
    "two_opt",
    "or_opt",
    "swap_delta",
    "swap",
    "order_moves",
    "insert",
    "insert_from",
    "replaced",
    "without",
    "put_in",
    "replaced_in_full",
    "replace",
    "replace_in",
    "refill_bound",
    "cannot_win",
    "losing_bound",
    "direct_reward",
    "refill",
    "refill_in",
    "flip_build",
    "flip_refill",
    "squeeze",
    "insert_repair",
    "penalty_node",
    "narrowable",
    "local_search",
]
