"""The layouts of the kernels' arguments, and their constants.

numba reads module-level ints as compile-time constants, so the kernels index their
arrays by these names at no cost."""

from __future__ import annotations

# The kernels take their state as flat arrays (numba compiles them to plain loops); these
# names are the arrays' layouts.  numba reads module-level ints as compile-time constants.

#: Layout of ``par``: the three frontload parameters, the budget limit, the tail's reward,
#: the exponent of the added cost in Insert's gain-per-cost ratio, about how many
#: whole-tail removals a refill pass tries (``inf``: every one), and the share of the
#: path those removals reach (1: up to the whole path).
PAR = ("f0", "f1", "f2", "limit", "tail_reward", "alpha", "refill_tail", "refill_reach")
P_F0, P_F1, P_F2, P_LIMIT, P_TAIL_REWARD, P_ALPHA, P_REFILL_TAIL, P_REFILL_REACH = range(len(PAR))
#: Layout of ``ip``: frontload kind (:data:`CONSTANT`, :data:`LOGISTIC`,
#: :data:`EXPONENTIAL`), root, tail (-1 for a free end), 1 when the costs obey the
#: triangle inequality (else 0), and the *halt* flag: another thread sets it to 1 at the
#: time limit, and every kernel then returns at its next check with the solution it
#: holds, which is always a valid one (see :func:`halted`).
IP = ("kind", "root", "tail", "metric", "halt")
I_KIND, I_ROOT, I_TAIL, I_METRIC, I_HALT = range(len(IP))
#: Frontload kinds.
CONSTANT, LOGISTIC, EXPONENTIAL = 0, 1, 2
#: Layout of ``info``, the best solution's record: its objective, its length, its cost.
INFO = ("objective", "length", "cost")
B_OBJECTIVE, B_LENGTH, B_COST = range(len(INFO))
#: The moves of :func:`local_search`, in the order it tries them: the cheap ones, then
#: (from :data:`REFILL` on) the compound ones.
MOVES = ("two_opt", "or_opt", "swap", "backward_swap", "insert", "replace", "refill",
         "squeeze", "repair", "flip")  # fmt: skip
TWO_OPT, OR_OPT, SWAP, BACKWARD_SWAP, INSERT, REPLACE, REFILL, SQUEEZE, REPAIR, FLIP = range(
    len(MOVES)
)

# The kernels take their inputs as a few plain tuples (numba passes a tuple of arrays
# as cheaply as its arrays, and a named tuple at twice the cost of a call); these
# names are their layouts, and each kernel unpacks what it reads at its top.

#: Layout of ``D``, the problem as the kernels see it: the costs ``C``, rewards ``R``,
#: the guided local search penalty of each node ``pen`` (in objective units), and the
#: float and integer parameters ``par`` and ``ip`` (:data:`PAR`, :data:`IP`).
DATA = ("C", "R", "pen", "par", "ip")
#: Layout of ``B``, a search's buffers: the candidate a move builds (``cand``), the work
#: sequences of removals and compound moves (``rem``, ``work``), and the current
#: solution's prefix arrays (``arr``: arrival costs, ``objp``: objective so far).
BUF = ("cand", "rem", "work", "arr", "objp")
#: Layout of ``S``, the local search's move settings (:func:`local_search`): most
#: passes, or-opt's segment length, the refill's run length, whether Squeeze runs,
#: Insert-repair's candidates, the move cap, the flip's run length.
SETTINGS = ("max_ls", "or_len", "refill_len", "squeeze", "repair_n", "cap", "flip_len")
#: Layout of ``keep``, the best solution seen under the true objective: its sequence
#: and its record (:data:`INFO`).
BEST = ("best", "info")
#: Layout of ``N``, what narrows a local search (:func:`local_search`): whether its
#: first pass may be narrowed, the visited nodes whose penalty changed, by how much, the
#: refill's memo, and each node's nearest nodes (``near[u]``, an empty array: none),
#: which Replace tries ``u`` next to on long paths (:data:`GRANULAR_LENGTH`).
NARROW = ("narrow", "focus", "delta", "memo", "near")
#: Layout of ``then``, what the last local search converged at (:func:`narrowable`):
#: its path, used marks, penalties and parameters.
CONVERGED = ("last", "used", "pen", "par")

EPS = 1e-10
#: Path length (visited nodes) from which Replace puts a node ``u`` only next to one of
#: its nearest nodes (``N.near``), a granular neighbourhood: a scan of every position of
#: every removal is O(k^2 n), and on a path of 300 nodes it took most of the run.
GRANULAR_LENGTH = 100
#: Relative margin below the budget within which Insert and Replace sum a candidate in
#: full rather than by the shifted evaluation, so that its feasibility is decided by the
#: costs summed in path order, as the evaluator sums them.
FULL_SUM_MARGIN = 1e-9
#: Largest |exponent| of the shifted evaluation (:func:`shift_prepare`): products of two
#: such exponentials stay far from overflow and underflow.
SHIFT_EXP = 300.0
