"""Not-a-knot cubic spline on a uniform grid, in elementwise arithmetic only.

The same spline as ``scipy.interpolate.CubicSpline(x, y, bc_type="not-a-knot")`` (agreeing to rounding, tested),
solved here because the result must not depend on the machine: scipy solves the spline's banded system with
LAPACK, whose OpenBLAS kernels are chosen per CPU (``DYNAMIC_ARCH``) and round differently, so the finger's pose
table, and every lockstep run and golden bag after it, moved in the last bits from one CPU to another. Elementwise
numpy operations (``+ - * /``) are IEEE 754 operations on every CPU, so this table is the same wherever the
closed-form values it is fitted to are.

With second derivatives ``M_i`` at nodes spaced ``h`` apart, the interior conditions are
``M_{i-1} + 4 M_i + M_{i+1} = 6 (y_{i+1} - 2 y_i + y_{i-1}) / h^2``; not-a-knot (a continuous third derivative at
the second and the second-last node) on a uniform grid makes the first and the last of them ``6 M_1 = r_1`` and
``6 M_{n-1} = r_{n-1}``, and the rest is a tridiagonal system solved by the Thomas algorithm.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def not_a_knot_coefficients(values: FloatArray, h: float) -> FloatArray:
    """Coefficients ``c[p, i, j]`` of ``t**p`` (``p`` = 0..3, ``t = x - x_i`` in cell ``i``) of the spline through
    ``values[:, j]`` at nodes ``x_i = x_0 + i h``; at least four nodes."""
    y = np.asarray(values, dtype=np.float64)
    nodes = y.shape[0]
    if nodes < 4:
        raise ValueError(f"{nodes} nodes: a not-a-knot cubic spline needs at least 4")
    if not h > 0.0:
        raise ValueError(f"h = {h}: the node spacing must be positive")
    n = nodes - 1  # cells
    rhs = (y[2:] - 2.0 * y[1:-1] + y[:-2]) * (6.0 / (h * h))  # rows 1..n-1
    m = np.empty_like(y)
    m[1] = rhs[0] / 6.0
    m[n - 1] = rhs[-1] / 6.0
    _thomas_interior(m, rhs, n)
    m[0] = 2.0 * m[1] - m[2]
    m[n] = 2.0 * m[n - 1] - m[n - 2]
    c = np.empty((4, n, *y.shape[1:]))
    c[0] = y[:-1]
    c[1] = (y[1:] - y[:-1]) / h - h * (2.0 * m[:-1] + m[1:]) / 6.0
    c[2] = m[:-1] / 2.0
    c[3] = (m[1:] - m[:-1]) / (6.0 * h)
    return c


def _thomas_interior(m: FloatArray, rhs: FloatArray, n: int) -> None:
    """``M_2 .. M_{n-2}`` in place from ``M_{i-1} + 4 M_i + M_{i+1} = r_i`` with ``M_1`` and ``M_{n-1}`` known."""
    first, last = 2, n - 2
    if last < first:
        return
    d = rhs[first - 1 : last].copy()  # r_2 .. r_{n-2}
    d[0] -= m[1]
    d[-1] -= m[n - 1]
    size = last - first + 1
    upper = np.empty(size)  # the forward sweep's modified super-diagonal (diagonal 4, off-diagonals 1)
    upper[0] = 1.0 / 4.0
    d[0] = d[0] / 4.0
    for k in range(1, size):
        pivot = 4.0 - upper[k - 1]
        upper[k] = 1.0 / pivot
        d[k] = (d[k] - d[k - 1]) / pivot
    m[last] = d[-1]
    for k in range(size - 2, -1, -1):
        d[k] = d[k] - upper[k] * d[k + 1]
        m[first + k] = d[k]
