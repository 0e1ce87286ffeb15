"""``prosthesis design pullout``: the pull-out torque-speed curve of each motor preset, from the dynamic model.

A stepper driven at a constant step rate follows its command as long as the load angle stays below pi/2; the load
torque at which it falls out of step is its pull-out torque at that speed (REFERENCE.md §3). At speed the chopper
runs out of voltage: the phase current it can force falls, and so does the torque.

Dynamic curve. For each rotor speed ``omega`` on a grid, :class:`StepperDrive` (the plant's motor model, averaged
chopper) is commanded at that speed (the driver's ``max_speed`` raised to it), runs unloaded through its
acceleration ramp and ``settle_time``, and then meets an external load torque rising linearly from zero to
``load_top = 1.1 Km I_limit + T_detent`` (above anything the motor can carry) over ``ramp_time``. The pull-out
torque is the load at the first macro step that reports lost steps; ``inf`` if the motor carried the whole ramp,
zero if it fell out of step before the load began. The phase current amplitude ``sqrt(i_a^2 + i_b^2)`` (the two
phases are in quadrature, so this is the amplitude at every instant) is averaged over the 20 ms before the loss,
i.e. near the pull-out load angle, where the current is in phase with the back-EMF.

Analytic limit (single phase, the chopper's voltage limit): with the current in phase with the back-EMF (load angle
pi/2) the supply ``V`` drives at most the amplitude ``I`` of
``V = sqrt((I R + Km omega)^2 + (Nr omega L I)^2)`` (:func:`voltage_limited_current`, clamped to the current
limit), and the shaft carries ``Km I`` (:func:`holding_torque` at pi/2) less viscous ``D omega`` and Coulomb
friction. Below the corner speed (where that current first falls below the limit) it is the current-limited torque;
above, it is a lower bound, for two reasons the single-phase formula leaves out: the averaged chopper clamps each
phase voltage at ``+-V`` separately, so the voltage flattens towards a square wave whose fundamental reaches
``4 V / pi``; and the current may lag the back-EMF. The current phasor that maximises the torque under
``|E + Z I| <= 4 V / pi`` (``Z = R + j Nr omega L``) gives ``I cos(phi) = (4 V |Z| / pi - E R) / |Z|^2``,
clamped to the current limit: the upper bound :func:`square_wave_current_bound`. The dynamic curve lies between
the two bounds to within the detent torque amplitude, which both ignore (``test/test_pullout.py``).
"""

from __future__ import annotations

import argparse
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from prosthesis_base.params import replace
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.linear import electrical_damping
from prosthesis_sim.models.stepper import (
    StepperDrive,
    StepperParams,
    holding_torque,
    stepper_preset,
    voltage_limited_current,
)

PRESETS = ("nema17_17hs4401", "pm48")
PULLOUT_LOAD_ANGLE = -0.5 * math.pi  #: electrical load angle of the largest torque (rotor lagging)
MACRO_STEP = 1e-3  #: [s]
LOAD_TOP_FACTOR = 1.1  #: the load ramp ends at this times Km I_limit, plus the detent amplitude
SPEED_SPAN = (0.03, 1.1)  #: speed grid as fractions of the no-current speed V / Km
SQUARE_WAVE_FUNDAMENTAL = 4.0 / math.pi  #: fundamental of a +-1 square wave
CURRENT_WINDOW = 20  #: macro steps before the loss of steps over which the current amplitude is averaged


@dataclass(frozen=True)
class PulloutPoint:
    """One speed of the curve (SI units)."""

    speed: float  #: rotor speed [rad/s]
    step_rate: float  #: full steps per second
    pullout_torque: float  #: external load at which the dynamic model lost steps [N*m] (inf: carried the ramp)
    current_amplitude: float  #: mean sqrt(i_a^2 + i_b^2) over the 20 ms before the loss [A] (NaN: lost unloaded)
    analytic_current: float  #: :func:`voltage_limited_current` [A]
    analytic_torque: float  #: Km I - D omega - T_coulomb with the analytic current [N*m] (lower bound)
    upper_bound: float  #: the same with :func:`square_wave_current_bound` [N*m]


@dataclass(frozen=True)
class PulloutCurve:
    """The dynamic pull-out curve of one preset with its analytic bounds."""

    preset: str
    motor: StepperParams
    driver: DriverParams
    points: tuple[PulloutPoint, ...]

    @property
    def corner_speed(self) -> float:
        """Highest rotor speed at which the supply still drives the full current limit [rad/s]."""
        return corner_speed(self.motor, self.driver)


def friction_torque(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """The motor's own loss torque at speed ``omega`` [N*m]: viscous ``D omega``, the chopper's electrical damping
    (:func:`prosthesis_sim.models.linear.electrical_damping`, zero with full back-EMF feed-forward) and Coulomb
    friction."""
    return (motor.viscous_friction + electrical_damping(motor, driver)) * abs(omega) + motor.coulomb_friction


def pullout_torque_limit(motor: StepperParams, driver: DriverParams, current: float, omega: float) -> float:
    """External load the motor carries at the pull-out load angle with phase current ``current`` [N*m]."""
    return holding_torque(motor, current, PULLOUT_LOAD_ANGLE) - friction_torque(motor, driver, omega)


def square_wave_current_bound(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """Largest in-phase current ``I cos(phi)`` [A] with a square-wave fundamental and a lagging current (module doc)."""
    w = abs(omega)
    r = motor.phase_resistance
    z = math.hypot(r, motor.rotor_teeth * w * motor.phase_inductance)
    in_phase = (SQUARE_WAVE_FUNDAMENTAL * driver.supply_voltage * z - motor.torque_constant * w * r) / (z * z)
    return max(0.0, min(in_phase, driver.current_limit))


def corner_speed(motor: StepperParams, driver: DriverParams) -> float:
    """Highest speed at which :func:`voltage_limited_current` still equals the current limit [rad/s] (bisection)."""
    lo, hi = 0.0, driver.supply_voltage / motor.torque_constant
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if voltage_limited_current(motor, driver, mid) >= driver.current_limit:
            lo = mid
        else:
            hi = mid
    return lo


def measure_point(motor: StepperParams, driver: DriverParams, omega: float, ramp_time: float = 0.5,
                  settle_time: float = 0.05) -> PulloutPoint:
    """Run the dynamic model at constant speed ``omega`` against a rising load (module docstring)."""
    drv = replace(driver, max_speed=max(driver.max_speed, omega))
    drive = StepperDrive(motor, drv)
    drive.command(omega * (1.0 + settle_time + ramp_time) + 1.0, omega)  # never reached within the run
    load_top = LOAD_TOP_FACTOR * holding_torque(motor, drv.current_limit, PULLOUT_LOAD_ANGLE) + motor.detent_torque
    amplitudes: deque[float] = deque(maxlen=CURRENT_WINDOW)
    pullout = math.inf
    steps_unloaded = math.ceil(omega / drv.max_acceleration / MACRO_STEP) + math.ceil(settle_time / MACRO_STEP)
    steps_ramp = math.ceil(ramp_time / MACRO_STEP)
    for k in range(steps_unloaded + steps_ramp):
        load = load_top * max(0, k + 1 - steps_unloaded) / steps_ramp
        state = drive.advance(MACRO_STEP, -load)
        if state.lost_steps:
            pullout = load
            break
        amplitudes.append(math.hypot(state.i_a, state.i_b))
    analytic = voltage_limited_current(motor, drv, omega)
    return PulloutPoint(
        speed=omega, step_rate=omega / motor.full_step, pullout_torque=pullout,
        current_amplitude=sum(amplitudes) / len(amplitudes) if pullout > 0.0 else math.nan,
        analytic_current=analytic, analytic_torque=pullout_torque_limit(motor, drv, analytic, omega),
        upper_bound=pullout_torque_limit(motor, drv, square_wave_current_bound(motor, drv, omega), omega))


def speed_grid(motor: StepperParams, driver: DriverParams, points: int) -> list[float]:
    """``points`` speeds from 3 % of the no-current speed ``V / Km`` (where the back-EMF alone uses the supply) to
    110 % of it, or to the speed where even the upper bound no longer carries the motor's own friction."""
    top = SPEED_SPAN[1] * driver.supply_voltage / motor.torque_constant
    lo, hi = 0.0, top
    if pullout_torque_limit(motor, driver, square_wave_current_bound(motor, driver, hi), hi) < 0.0:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if pullout_torque_limit(motor, driver, square_wave_current_bound(motor, driver, mid), mid) >= 0.0:
                lo = mid
            else:
                hi = mid
        top = hi
    return [float(w) for w in np.linspace(SPEED_SPAN[0] * driver.supply_voltage / motor.torque_constant, top, points)]


def curve(preset: str, points: int = 16, ramp_time: float = 0.5, speeds: Sequence[float] | None = None
          ) -> PulloutCurve:
    """The dynamic pull-out curve of a motor preset (``config/motor_<preset>.yaml``)."""
    motor, driver = stepper_preset(preset)
    grid = list(speeds) if speeds is not None else speed_grid(motor, driver, points)
    return PulloutCurve(preset, motor, driver, tuple(measure_point(motor, driver, w, ramp_time) for w in grid))


# --------------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------------


def report(c: PulloutCurve) -> list[str]:
    m, d = c.motor, c.driver
    stall = holding_torque(m, d.current_limit, PULLOUT_LOAD_ANGLE)
    lines = [
        f"{c.preset}: Km {m.torque_constant:g} N*m/A, R {m.phase_resistance:g} ohm, L {m.phase_inductance * 1e3:g} mH, "
        f"Nr {m.rotor_teeth}, D {m.viscous_friction:g} N*m*s/rad, detent {m.detent_torque:g} N*m; "
        f"{d.supply_voltage:g} V, {d.current_limit:g} A: Km*I = {stall:.4g} N*m, corner speed "
        f"{c.corner_speed:.1f} rad/s ({c.corner_speed / m.full_step:.0f} full steps/s), back-EMF = supply at "
        f"{d.supply_voltage / m.torque_constant:.1f} rad/s",
        f"{'speed':>7} {'steps/s':>8} {'I model':>8} {'I analyt':>8} {'T pull-out':>10} {'T analyt':>9} "
        f"{'T upper':>8} {'dyn/analyt':>10}",
        f"{'rad/s':>7} {'':>8} {'A':>8} {'A':>8} {'N*m':>10} {'N*m':>9} {'N*m':>8} {'':>10}",
    ]
    for p in c.points:
        ratio = f"{p.pullout_torque / p.analytic_torque:10.3f}" if p.analytic_torque > 0 else f"{'-':>10}"
        current = f"{p.current_amplitude:8.3f}" if math.isfinite(p.current_amplitude) else f"{'-':>8}"
        lines.append(f"{p.speed:7.1f} {p.step_rate:8.0f} {current} {p.analytic_current:8.3f} "
                     f"{p.pullout_torque:10.4f} {p.analytic_torque:9.4f} {p.upper_bound:8.4f} {ratio}")
    below = [p for p in c.points if p.speed <= c.corner_speed and math.isfinite(p.pullout_torque)]
    if below:
        worst = max(abs(p.pullout_torque - p.analytic_torque) for p in below)
        lines.append(f"below the corner speed the dynamic pull-out torque is within {worst * 1e3:.1f} mN*m of the "
                     f"analytic limit (detent amplitude {m.detent_torque * 1e3:g} mN*m); above it the analytic limit "
                     "(current in phase with the back-EMF) is a lower bound, the square-wave lagging-current bound "
                     "an upper one")
    return lines


def plot(path: Path, curves: Sequence[PulloutCurve]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(curves), figsize=(5.5 * len(curves), 8), squeeze=False)
    for col, c in enumerate(curves):
        m = c.motor
        w = np.array([p.speed for p in c.points])
        dyn = np.array([p.pullout_torque for p in c.points])
        top, bottom = axes[0, col], axes[1, col]
        fine = np.linspace(0.0, float(w.max()), 300)
        d = c.driver
        analytic = [max(0.0, pullout_torque_limit(m, d, voltage_limited_current(m, d, x), x)) for x in fine]
        upper = [max(0.0, pullout_torque_limit(m, d, square_wave_current_bound(m, d, x), x)) for x in fine]
        top.plot(fine, analytic, "b-", label="analytic limit (current in phase with back-EMF)")
        top.plot(fine, upper, "b:", label="square-wave, lagging-current bound")
        finite = np.isfinite(dyn)
        top.plot(w[finite], dyn[finite], "ko", label="dynamic model: lost steps")
        if (~finite).any():
            top.plot(w[~finite], np.zeros(int((~finite).sum())), "k^", label="carried the whole ramp")
        top.axvline(c.corner_speed, color="tab:gray", ls="--", lw=1, label=f"corner {c.corner_speed:.0f} rad/s")
        top.set_ylabel("pull-out load torque [N*m]")
        top.set_title(f"{c.preset}: {c.driver.supply_voltage:g} V, {c.driver.current_limit:g} A")
        sec = top.secondary_xaxis("top", functions=(lambda x, fs=m.full_step: x / fs,
                                                    lambda s, fs=m.full_step: s * fs))
        sec.set_xlabel("full steps per second")
        top.grid(True, alpha=0.3)
        top.legend(fontsize=7)
        top.set_ylim(bottom=0)
        bottom.plot(fine, [voltage_limited_current(m, c.driver, x) for x in fine], "b-",
                    label="voltage_limited_current")
        bottom.plot(w, [p.current_amplitude for p in c.points], "ko", label="dynamic model, at pull-out")
        bottom.set_xlabel("rotor speed [rad/s]")
        bottom.set_ylabel("phase current amplitude [A]")
        bottom.grid(True, alpha=0.3)
        bottom.legend(fontsize=7)
        bottom.set_ylim(bottom=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", type=Path, default=Path("runs/design_pullout.png"), help="PNG to write")
    parser.add_argument("--presets", nargs="+", default=list(PRESETS), help="motor presets (default: %(default)s)")
    parser.add_argument("--points", type=int, default=16, help="speeds per preset (default 16)")
    parser.add_argument("--ramp-time", type=float, default=0.5, help="load ramp duration [s] (default 0.5)")


def run(args: argparse.Namespace) -> int:
    import sys

    if args.points < 2 or not args.ramp_time > 0.0:
        print("prosthesis design pullout: --points must be >= 2 and --ramp-time > 0", file=sys.stderr)
        return 2
    curves = [curve(p, args.points, args.ramp_time) for p in args.presets]
    for c in curves:
        for line in report(c):
            print(line)
    plot(args.output, curves)
    print(f"wrote {args.output}")
    return 0
