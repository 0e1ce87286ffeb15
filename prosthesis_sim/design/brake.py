"""`prosthesis design brake`: the paper's Table 2 reproduced, the correct ring-area torque beside it, and the
"1.25× larger outer radius almost doubles the torque" claim checked (paper section 4, Table 2).

Assumption for the side-by-side values: the paper's constant π·p·f/3 = 3×10⁵ N/m² is read with ``f`` = the
dry friction coefficient (``--friction-coefficient``, default the brake's 0.3) and ``p`` acting on the real
annulus π(R_out² − R_int²), the paper's own ``p'`` definition. That gives ``p`` and the clamp force
``F = p·π(R_out² − R_int²)`` of each row; the correct torque is computed for that same ``F``.

With ``--output/-o PATH`` a PNG of |torque| against R_out is written (matplotlib, Agg); no PNG by default.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from prosthesis_base.errors import ParameterError
from prosthesis_sim.models.brake import (
    BrakeParams,
    Table2Result,
    annulus_area,
    paper_static_torque,
    ring_static_torque,
    table2_rows,
    table2_torque,
    uniform_wear_torque,
)

OUTER_RADIUS_FACTOR = 1.25
#: conclusion 2 of the paper: "the ranges of changes in the braking torque ... from 200 to 450 N m 10^-2" [N·m]
CLAIMED_RANGE = (2.0, 4.5)

#: (clamp force [N], friction coefficient, r_int [m], r_out [m]) -> torque of one face [N·m]
TorqueModel = Callable[[float, float, float, float], float]


@dataclass(frozen=True)
class RatioClaim:
    """Torque ratio when R_out grows by ``factor`` at fixed R_int, under two readings of "the same brake"."""

    r_int: float  #: [m]
    r_out: float  #: [m] before the change
    factor: float
    same_pressure: float  #: p fixed (clamp force grows with the area): paper's Table 2 reading
    same_force_ring: float  #: clamp force fixed (same spring), uniform pressure, ring area
    same_force_paper: float  #: clamp force fixed, the paper's own closing formula
    same_force_wear: float  #: clamp force fixed, uniform wear
    area: float  #: friction-face area ratio = clamp-force ratio at fixed pressure


def ratio_claim(r_int: float, r_out: float, factor: float = OUTER_RADIUS_FACTOR, mu: float = 0.3) -> RatioClaim:
    """Ratios M(factor·R_out)/M(R_out) (paper: "increases the braking torque almost twice")."""
    big = factor * r_out

    def at_same_force(torque: TorqueModel) -> float:
        return torque(1.0, mu, r_int, big) / torque(1.0, mu, r_int, r_out)

    return RatioClaim(
        r_int=r_int,
        r_out=r_out,
        factor=factor,
        same_pressure=table2_torque(r_int, big) / table2_torque(r_int, r_out),
        same_force_ring=at_same_force(ring_static_torque),
        same_force_paper=at_same_force(paper_static_torque),
        same_force_wear=at_same_force(uniform_wear_torque),
        area=annulus_area(r_int, big) / annulus_area(r_int, r_out),
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of `prosthesis design brake`."""
    defaults = BrakeParams()
    parser.add_argument(
        "--friction-coefficient",
        type=float,
        default=defaults.friction_coefficient,
        help="dry friction coefficient f used to split the paper's pi*p*f/3 into p (default %(default)s)",
    )
    parser.add_argument(
        "--pressure-friction",
        type=float,
        default=defaults.paper_pressure_friction,
        help="the paper's pi*p*f/3 [N/m^2] (default %(default)g, reproduces Table 2)",
    )
    parser.add_argument("--output", "-o", type=Path, default=None, help="write a PNG of torque vs R_out here")


def _table_lines(rows: tuple[Table2Result, ...]) -> list[str]:
    head = (
        f"{'n':>2} {'Rint cm':>7} {'Rout cm':>7} {'printed':>9} {'computed':>11} {'match':>5}"
        f" {'p MPa':>6} {'F N':>7} {'ring N·m':>9} {'wear N·m':>9} {'ring/paper':>10}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r.n:>2} {r.r_int * 100:>7.2f} {r.r_out * 100:>7.2f} {r.printed_x100:>9} {r.rounded_x100:>11}"
            f" {'yes' if r.matches_print else 'NO':>5} {r.pressure / 1e6:>6.3f} {r.clamp_force:>7.1f}"
            f" {r.torque_ring:>9.4f} {r.torque_wear:>9.4f} {r.torque_ring / r.torque_paper:>10.3f}"
        )
    return lines


def _claim_lines(mu: float) -> list[str]:
    lines = [f"Claim: outer diameter x{OUTER_RADIUS_FACTOR} 'increases the braking torque almost twice':"]
    claims = [ratio_claim(r_int, 0.02, mu=mu) for r_int in (0.005, 0.0075)]
    for c in claims:
        lines.append(
            f"  R_int {c.r_int * 100:.2f} cm, R_out 2 -> 2.5 cm: same pressure x{c.same_pressure:.3f}"
            f" (clamp force x{c.area:.3f}); same spring force x{c.same_force_ring:.3f} (ring),"
            f" x{c.same_force_paper:.3f} (paper formula), x{c.same_force_wear:.3f} (wear)"
        )
    lines.append(
        "  'almost twice' holds only at fixed pressure, i.e. with a spring force that grows with the face area;"
        f" with the same spring the torque grows by x{min(c.same_force_wear for c in claims):.2f}"
        f"-{max(c.same_force_ring for c in claims):.2f}."
    )
    return lines


def table2_range(rows: tuple[Table2Result, ...]) -> tuple[float, float]:
    """Smallest and largest |M_fr| of the Table 2 rows [N·m]."""
    torques = [-r.torque_paper for r in rows]
    return min(torques), max(torques)


def range_line(rows: tuple[Table2Result, ...]) -> str:
    """Table 2's span against the range conclusion 2 claims for it."""
    low, high = table2_range(rows)
    c_low, c_high = CLAIMED_RANGE
    agrees = abs(low - c_low) <= 0.005 * c_low and abs(high - c_high) <= 0.005 * c_high
    verdict = "agrees with" if agrees else "does NOT match"
    return (f"Range of |M_fr| in Table 2: {low:.3f} - {high:.3f} N·m; it {verdict} the {c_low:.1f}-{c_high:.1f} N·m "
            f"that conclusion 2 states for it (lower end {(low / c_low - 1) * 100:+.1f} %, upper end "
            f"{(high / c_high - 1) * 100:+.1f} %); no row of the table gives {c_low:.1f} or {c_high:.1f} N·m.")


def report(friction_coefficient: float, pressure_friction: float) -> list[str]:
    """The text `prosthesis design brake` prints."""
    rows = table2_rows(pressure_friction, friction_coefficient)
    lines = [
        "Table 2 (values x10^2 as printed: R [m], M_fr [N·m]); paper convention"
        f" M_fr = -(pi p f/3)(R_out^3 - R_int^3), pi p f/3 = {pressure_friction:g} N/m^2.",
        f"Beside it, assuming f = {friction_coefficient:g} and p on the real annulus: p, F = p*pi(R_out^2-R_int^2),"
        " and the correct torque at that same F (N·m, negative = opposes motion).",
        *_table_lines(rows),
        f"All rows match the print: {'yes' if all(r.matches_print for r in rows) else 'NO'}."
        " The paper integrates over pi r dr instead of the ring 2 pi r dr, so for the same clamp force the"
        " correct uniform-pressure torque is exactly twice the paper's.",
        range_line(rows),
        *_claim_lines(friction_coefficient),
    ]
    return lines


def plot(path: Path, friction_coefficient: float, pressure_friction: float) -> None:
    """PNG of |M| against R_out for R_int 0.5 and 0.75 cm: paper and ring area at the paper's pressure,
    and the ring torque of the default brake's fixed spring force."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    pressure = 3.0 * pressure_friction / (np.pi * friction_coefficient)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r_int, colour in ((0.005, "tab:blue"), (0.0075, "tab:orange")):
        r_out = np.linspace(r_int * 1.6, 0.026, 200)
        paper = [-table2_torque(r_int, r) for r in r_out]
        ring = [ring_static_torque(pressure * annulus_area(r_int, r), friction_coefficient, r_int, r) for r in r_out]
        ax.plot(r_out * 100, paper, color=colour, label=f"paper (pi r dr), R_int {r_int * 100:g} cm")
        ax.plot(r_out * 100, ring, color=colour, ls="--", label=f"ring (2 pi r dr), R_int {r_int * 100:g} cm")
    default = BrakeParams()
    r_out = np.linspace(default.r_int * 1.6, 0.026, 200)
    fixed = [ring_static_torque(default.spring_force, friction_coefficient, default.r_int, r) for r in r_out]
    ax.plot(r_out * 100, fixed, "k:", label=f"ring, fixed spring force {default.spring_force:g} N, R_int 0.5 cm")
    rows = table2_rows(pressure_friction, friction_coefficient)
    ax.plot([r.r_out * 100 for r in rows], [-float(r.printed_x100) / 100 for r in rows], "ko", label="Table 2 print")
    ax.set_xlabel("R_out [cm]")
    ax.set_ylabel("|M_fr| [N·m]")
    ax.set_title(f"Brake static torque at p = {pressure / 1e6:.3f} MPa, f = {friction_coefficient:g}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Print the report; write the PNG if asked.

    Returns 2 for an impossible option, 1 if with the paper's own constant a Table 2 row does not match its
    print, else 0.
    """
    try:
        brake = BrakeParams(
            friction_coefficient=args.friction_coefficient, paper_pressure_friction=args.pressure_friction
        )
    except ParameterError as exc:
        print(f"prosthesis design brake: {exc}", file=sys.stderr)
        return 2
    for line in report(brake.friction_coefficient, brake.paper_pressure_friction):
        print(line)
    if args.output is not None:
        plot(args.output, brake.friction_coefficient, brake.paper_pressure_friction)
        print(f"wrote {args.output}")
    if brake.paper_pressure_friction != BrakeParams().paper_pressure_friction:
        return 0
    return 0 if all(r.matches_print for r in table2_rows(friction_coefficient=brake.friction_coefficient)) else 1
