"""Recurrent approximation of the stepper's sine nonlinearity (paper eq. 2) as a reusable linearizer.

Eq. (2) replaces ``sin(p theta)`` near the last iterate ``theta_n`` by its first-order Taylor (Newton) step

    sin(p theta_{n+1}) ~ sin(p theta_n) + p cos(p theta_n) (theta_{n+1} - theta_n),

and likewise ``cos``. Its error is the Taylor remainder, bounded a priori by ``(p dtheta)^2 / 2`` with
``dtheta = theta_{n+1} - theta_n`` because ``|sin''| <= 1``.

Iterated ("recurrent converging sequence", the paper's aim): to reach ``x = p theta`` from a known ``x_0``, take
``n`` steps of ``d = (x - x_0)/n``, each a Newton step about the last iterate, carrying sine and cosine together:

    s_{k+1} = s_k + c_k d,   c_{k+1} = c_k - s_k d.

As a complex number ``c + i s`` one step multiplies by ``1 + i d`` instead of ``exp(i d)``; the local error is
``|exp(i d) - 1 - i d| <= d^2/2`` and the step amplifies earlier errors by ``rho = sqrt(1 + d^2)``, so after
``n`` steps the error of either component is at most ``(rho^n - 1)/(rho - 1) * d^2/2`` (about ``(x - x_0)^2/(2n)``).
:func:`iterations_for_tolerance` returns the a-priori iteration count after which the relative error of
``sin(x)`` is below a requested tolerance.

The stepper core uses the single-step form (``solver="recurrent"``): within an RK4 sub-step the stage values of
``sin``/``cos(Nr theta)`` are eq. (2) steps from the sub-step's start, one exact evaluation per sub-step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def linearized_sin(x: float, x_n: float) -> float:
    """Eq. (2): ``sin(x_n) + cos(x_n) (x - x_n)`` (``x = p theta``)."""
    return math.sin(x_n) + math.cos(x_n) * (x - x_n)


def step_error_bound(dx: float) -> float:
    """A-priori bound ``(p dtheta)^2 / 2`` of one eq. (2) step of size ``dx = p dtheta``."""
    return 0.5 * dx * dx


@dataclass(frozen=True)
class RecurrentResult:
    """Result of ``n`` iterated eq. (2) steps from ``x0`` to ``x``."""

    x: float
    steps: int
    sin: float  #: approximated sin(x)
    cos: float  #: approximated cos(x)
    bound: float  #: a-priori bound of |sin error| (and |cos error|)

    @property
    def error(self) -> float:
        """Actual |sin error| (for checking the bound)."""
        return abs(self.sin - math.sin(self.x))

    @property
    def relative_error(self) -> float:
        exact = math.sin(self.x)
        return self.error / abs(exact) if exact != 0.0 else math.inf


def iterated_bound(x: float, steps: int, x0: float = 0.0) -> float:
    """A-priori bound ``(rho^n - 1)/(rho - 1) d^2/2`` of ``steps`` iterated eq. (2) steps from ``x0`` to ``x``."""
    if steps < 1:
        raise ValueError(f"steps = {steps}: at least one step is needed")
    d = (x - x0) / steps
    if d == 0.0:
        return 0.0
    rho = math.sqrt(1.0 + d * d)
    # (rho^n - 1)/(rho - 1) computed stably
    growth = math.expm1(steps * math.log1p(d * d) / 2.0) / (rho - 1.0)
    return growth * 0.5 * d * d


def recurrent_sin(x: float, steps: int = 1, x0: float = 0.0) -> RecurrentResult:
    """Approximate ``sin(x)``, ``cos(x)`` by ``steps`` iterated Newton steps of eq. (2) from ``x0``."""
    if steps < 1:
        raise ValueError(f"steps = {steps}: at least one step is needed")
    d = (x - x0) / steps
    s, c = math.sin(x0), math.cos(x0)
    for _ in range(steps):
        s, c = s + c * d, c - s * d
    return RecurrentResult(x, steps, s, c, iterated_bound(x, steps, x0))


def iterations_for_tolerance(x: float, rel_tol: float, x0: float = 0.0, max_steps: int = 10**9) -> int:
    """Smallest iteration count whose a-priori bound keeps the relative error of ``sin(x)`` below ``rel_tol``."""
    if not (rel_tol > 0.0 and math.isfinite(rel_tol)):
        raise ValueError(f"rel_tol = {rel_tol}: must be a positive number")
    target = rel_tol * abs(math.sin(x))
    if target == 0.0:
        raise ValueError(f"sin({x}) = 0: a relative error is undefined there")
    # bound ~ (x - x0)^2 / (2 n) gives the first guess; then walk to the exact smallest n
    n = max(1, math.floor((x - x0) ** 2 / (2.0 * target)))
    while n > 1 and iterated_bound(x, n - 1, x0) <= target:
        n -= 1
    while iterated_bound(x, n, x0) > target:
        n += 1
        if n > max_steps:
            raise ValueError(f"more than {max_steps} iterations needed for rel_tol = {rel_tol}")
    return n


@dataclass(frozen=True)
class Table1Row:
    """One row of the paper's Table 1 and what eq. (2) gives for it."""

    n: int
    x: float  #: printed p theta_n
    printed_sin: float
    printed_next: float  #: printed p theta_{n+1}
    printed_eps_percent: float
    exact_sin: float  #: sin of the printed p theta_n
    approx: float  #: eq. (2) from the previous row's angle (row 1: from 0)
    eps_percent: float  #: relative error of approx against exact_sin [%]


#: The paper's Table 1 as printed: (p theta_n, sin(p theta_n), p theta_{n+1}, eps %).
TABLE1_PRINTED: tuple[tuple[float, float, float, float], ...] = (
    (0.015708, 0.015706904, 0.015706904, 0.008224254),
    (0.031415, 0.031409933, 0.031412516, 0.009595359),
    (0.047123, 0.047105212, 0.047109733, 0.010281236),
    (0.06283, 0.06278887, 0.062795326, 0.010693028),
    (0.078538, 0.078457036, 0.078465426, 0.010967781),
    (0.094245, 0.094105845, 0.094116167, 0.011164225),
    (0.109953, 0.109731436, 0.109743688, 0.011311728),
    (0.12566, 0.125329953, 0.125344132, 0.011426603),
    (0.141368, 0.14089755, 0.156448404, 0.01151864),
)


def table1() -> list[Table1Row]:
    """Reproduce Table 1: each row's ``p theta_{n+1}`` is eq. (2) about the previous row's angle."""
    rows: list[Table1Row] = []
    prev = 0.0
    for n, (x, s_p, nxt_p, eps_p) in enumerate(TABLE1_PRINTED, start=1):
        approx = linearized_sin(x, prev)
        exact = math.sin(x)
        rows.append(Table1Row(n, x, s_p, nxt_p, eps_p, exact, approx, abs(approx - exact) / exact * 100.0))
        prev = x
    return rows
