"""Piecewise-linear over-estimators of a frontloading function, for the exact models.

A MILP cannot hold the logistic ``F`` itself.  It holds instead, per segment
``[q_k, q_{k+1}]`` of ``[lo, hi]``, one line ``alpha_k + beta_k a`` that lies above ``F``
on the whole segment; a multiple-choice formulation picks the segment of each arrival
cost.  Because every line is above ``F``, the model's optimum, and so its dual bound,
bounds the true optimum from above.

Lines above ``F``:

- on a segment where ``F`` is **convex** (the logistic past its inflection ``k2``, the
  exponential everywhere), the chord through the segment's end points;
- on a segment where ``F`` is **concave** (the logistic before ``k2``), the tangent at a
  touch point inside the segment (its midpoint unless a refinement point asks
  otherwise), which lies above a concave function everywhere on the segment.

Both are exact at their touch points, so adding an incumbent's arrival costs as
breakpoints (and touch points) makes the estimator exact there: the refinement loop of
the MILP uses this.  Breakpoints are placed by curvature: the density follows
``sqrt(|F''|)``, which equidistributes the interpolation error ``|F''| h^2 / 8``.
A tiny absolute margin (``SAFETY``) is added to every line against float round-off.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from figop_opt.frontload import Frontload

__all__ = ["MAX_SEGMENTS", "SAFETY", "PiecewiseOverEstimator", "overestimator"]

#: The most segments an over-estimator is asked for (a model's ``segments``): each is a
#: line per node of the MILP and of CP-SAT's model.
MAX_SEGMENTS = 1_000

#: Absolute lift of every line, far above float round-off of F and far below any gap
#: tolerance.
SAFETY = 1e-12


@dataclass(frozen=True, eq=False)
class PiecewiseOverEstimator:
    """Lines ``alpha[k] + beta[k] * a`` above ``F`` on segments ``[q[k], q[k+1]]``.

    Attributes
    ----------
    q
        Segment end points, increasing, ``q[0] = lo`` and ``q[-1] = hi``.
    alpha, beta
        Intercept and slope of each segment's line.
    shape
        ``"concave"``, ``"convex"`` or ``"linear"`` per segment.
    error
        Largest excess of the estimator over ``F`` on ``[lo, hi]`` (measured on a fine
        grid: informative, not used for validity, which holds by construction).
    """

    q: NDArray[np.float64]
    alpha: NDArray[np.float64]
    beta: NDArray[np.float64]
    shape: tuple[str, ...]
    error: float

    @property
    def segments(self) -> int:
        return int(self.alpha.shape[0])

    def __call__(self, a: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """The estimator's value (the first segment containing ``a``)."""
        arr = np.asarray(a, dtype=np.float64)
        k = np.clip(np.searchsorted(self.q, arr, side="right") - 1, 0, self.segments - 1)
        return np.asarray(self.alpha[k] + self.beta[k] * arr, dtype=np.float64)


def _curvature_points(f: Frontload, lo: float, hi: float, count: int) -> NDArray[np.float64]:
    """``count + 1`` points on ``[lo, hi]`` with density following ``sqrt(|F''|)``."""
    grid = np.linspace(lo, hi, 4097)
    density = np.sqrt(np.abs(f.second_derivative(grid)))
    # A floor keeps flat stretches from being left without points.
    density = density + 0.05 * (density.max() if density.max() > 0 else 1.0)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(grid))))
    levels = np.linspace(0.0, cum[-1], count + 1)
    return np.asarray(np.interp(levels, cum, grid), dtype=np.float64)


class _Lines:
    """The segments of an over-estimator as they are built: each segment's start, line
    and shape."""

    def __init__(self) -> None:
        self.q: list[float] = []
        self.alpha: list[float] = []
        self.beta: list[float] = []
        self.shape: list[str] = []

    def add(self, start: float, alpha: float, beta: float, shape: str) -> None:
        self.q.append(start)
        self.alpha.append(alpha)
        self.beta.append(beta)
        self.shape.append(shape)

    def tangents(
        self,
        f: Frontload,
        base: NDArray[np.float64],
        extra: NDArray[np.float64],
        p0: float,
        p1: float,
        tol: float,
    ) -> None:
        """A concave piece: tangents at the midpoints of the curvature partition and at
        the refinement points; each tangent rules between its neighbours'
        intersections."""
        part = np.unique(np.concatenate([base[(base > p0) & (base < p1)], [p0, p1]]))
        mids = 0.5 * (part[1:] + part[:-1])
        touch = np.unique(np.concatenate([mids, extra[(extra >= p0) & (extra <= p1)]]))
        slopes = np.asarray(f.derivative(touch), dtype=np.float64)
        values = np.asarray(f(touch), dtype=np.float64)
        icpt = values - slopes * touch
        bounds = [p0]
        for j in range(touch.size - 1):
            ds = slopes[j] - slopes[j + 1]
            x = (icpt[j + 1] - icpt[j]) / ds if ds > 0 else 0.5 * (touch[j] + touch[j + 1])
            bounds.append(float(np.clip(x, touch[j], touch[j + 1])))
        bounds.append(p1)
        # A tangent rules only where it is the lowest; one that rules over less than
        # ``tol`` is dropped and the next kept one starts where it started (on a
        # concave piece every tangent lies above F on all of it).
        start: float | None = None
        for j in range(touch.size):
            if bounds[j + 1] - bounds[j] <= tol and touch.size > 1:
                start = bounds[j] if start is None else start
                continue
            self.add(bounds[j] if start is None else start, float(icpt[j]) + SAFETY,
                     float(slopes[j]), "concave")  # fmt: skip
            start = None

    def chords(
        self,
        f: Frontload,
        base: NDArray[np.float64],
        extra: NDArray[np.float64],
        p0: float,
        p1: float,
        tol: float,
        kind: str,
    ) -> None:
        """A convex or linear piece: chords between breakpoints (exact at each)."""
        inside = np.concatenate([base, extra])
        inside = inside[(inside >= p0) & (inside <= p1)]
        knots = np.unique(np.concatenate([inside, [p0, p1]]))
        knots = knots[np.concatenate(([True], np.diff(knots) > tol))]
        knots[-1] = p1
        if knots.size < 2:
            knots = np.array([p0, p1])
        for a, b in itertools.pairwise(knots):
            fa, fb = float(f(a)), float(f(b))
            slope = (fb - fa) / (b - a) if b > a else 0.0
            self.add(float(a), fa - slope * a + SAFETY, slope, kind)


def overestimator(
    f: Frontload,
    lo: float,
    hi: float,
    segments: int = 16,
    *,
    points: Iterable[float] = (),
) -> PiecewiseOverEstimator:
    """A piecewise-linear over-estimator of ``f`` on ``[lo, hi]``.

    Parameters
    ----------
    f
        The frontloading function.
    lo, hi
        The interval of arrival costs, ``lo < hi``.
    segments
        Number of curvature-placed segments (``>= 1``), before the extra points.
    points
        Extra costs to make the estimator exact at (refinement): each becomes a
        breakpoint and the touch point of the concave segments beside it.

    Raises
    ------
    ValueError
        If ``segments < 1``, the interval is empty, or it reaches so far that the
        lines' round-off exceeds 1e-6 (the costs need rescaling). Round-off below that
        is made up by lifting every line by twice the deficit measured on a fine grid.
    """
    return _overestimator(f, lo, hi, segments, points=points)


def _overestimator(
    f: Frontload,
    lo: float,
    hi: float,
    segments: int = 16,
    *,
    points: Iterable[float] = (),
) -> PiecewiseOverEstimator:
    """The work of :func:`overestimator`, whose docstring gives the arguments and the result."""
    if isinstance(segments, bool) or not isinstance(segments, int) or segments < 1:
        raise ValueError(f"segments (breakpoints) must be an int >= 1, got {segments!r}")
    if not hi > lo:
        raise ValueError(f"overestimator needs lo < hi, got lo={lo!r}, hi={hi!r}")
    pieces = f.curvature_intervals(lo, hi)
    base = _curvature_points(f, lo, hi, segments)
    extra = np.array([p for p in points if lo <= p <= hi], dtype=np.float64)
    lines = _Lines()
    tol = 1e-9 * (hi - lo)
    for p0, p1, kind in pieces:
        if kind == "concave":
            lines.tangents(f, base, extra, p0, p1, tol)
        else:
            lines.chords(f, base, extra, p0, p1, tol, kind)
    q_all, alpha, beta, shape = lines.q, lines.alpha, lines.beta, lines.shape
    q = np.array([*q_all, hi], dtype=np.float64)
    est = PiecewiseOverEstimator(q, np.array(alpha), np.array(beta), tuple(shape), 0.0)
    grid = np.linspace(lo, hi, 20001)
    excess = est(grid) - f(grid)
    deficit = -float(excess.min())
    if deficit > 1e-10:
        # Round-off of tangents taken far from the origin (arrival costs of 1e12, say):
        # lift every piece by what it lacks, twice over, so it stays an over-estimator.
        if deficit > 1e-6:
            raise ValueError(
                f"frontload F cannot be over-estimated piecewise-linearly in floating "
                f"point on arrival costs 0 to {hi:.3g} (in the model's units; off by "
                f"{deficit:.3g}): F changes over far less, or far more, than the budget; "
                "rescale the costs, the budget and F's parameters together, or use the "
                "dp, dssr or exact solver"
            )
        est = PiecewiseOverEstimator(q, est.alpha + 2.0 * deficit, est.beta, est.shape, 0.0)
        excess = est(grid) - f(grid)
    object.__setattr__(est, "error", float(excess.max()))
    return est
