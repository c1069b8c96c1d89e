"""Array functions whose results have the same bits on every x86-64 machine.

numpy dispatches ``exp`` (and ``log``, ``power`` and others) to AVX-512 code where the
CPU has it, whose results differ from the C library's in the last bit; SciPy's
``gaussian_filter`` builds its kernel with numpy's ``exp``.  A world's bits decide its
digest, the instances made in it and so the published sets, which must be made again
byte for byte anywhere; the worlds therefore take these two from here.  Both call the
C library's ``exp`` (what numpy calls on other CPUs) through :func:`math.exp`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

#: SciPy's default: the kernel reaches four standard deviations out.
TRUNCATE = 4.0


def exp(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``exp(x)`` element by element, once per distinct value (a world's clearances
    are few: square roots of integers times the cell size)."""
    values, where = np.unique(np.asarray(x, dtype=np.float64), return_inverse=True)
    out: NDArray[np.float64] = np.array([math.exp(v) for v in values.tolist()])[where]
    return out.reshape(np.shape(x))


def gaussian_kernel(sigma: float) -> NDArray[np.float64]:
    """The normalised 1-D Gaussian kernel of standard deviation ``sigma`` (cells),
    ``TRUNCATE`` deviations either side, as SciPy's ``gaussian_filter`` takes it."""
    radius = int(TRUNCATE * sigma + 0.5)
    scale = -0.5 / (sigma * sigma)
    phi = [math.exp(scale * float(i * i)) for i in range(-radius, radius + 1)]
    total = math.fsum(phi)
    return np.array([p / total for p in phi])


def gaussian_filter(
    a: NDArray[np.float64], sigma: float, mode: str = "reflect"
) -> NDArray[np.float64]:
    """SciPy's ``gaussian_filter(a, sigma, mode=mode)`` of a float array, with a kernel
    of the same bits on every machine (:func:`gaussian_kernel`)."""
    out = np.asarray(a, dtype=np.float64)
    if sigma <= 0:
        return out.copy()
    weights = gaussian_kernel(float(sigma))
    for axis in range(out.ndim):
        out = ndimage.correlate1d(out, weights, axis=axis, mode=mode)
    return out
