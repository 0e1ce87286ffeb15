"""``prosthesis design pullout``: the pull-out torque-speed curve of each motor preset, from the dynamic model.

A stepper driven at a constant step rate follows its command as long as the load angle stays below pi/2; the load
torque at which it falls out of step is its pull-out torque at that speed (docs/reference.md §3). At speed the chopper
runs out of voltage: the phase current it can force falls, and so does the torque.

Dynamic curve. For each rotor speed ``omega`` on a grid, :class:`StepperDrive` (the plant's motor model, averaged
chopper, the preset's back-EMF feed-forward, an ideal gear: the curve is the motor's) is commanded at that speed (the
driver's ``max_speed`` raised to it), runs unloaded through its acceleration ramp and ``settle_time``, and then
meets an external load torque rising linearly from zero to ``load_top = 1.1 Km I_limit + T_detent`` (above anything
the motor can carry) over ``ramp_time``. The pull-out torque is the load at the first macro step that reports lost
steps; ``inf`` if the motor carried the whole ramp, zero if it fell out of step before the load began. The phase
current amplitude ``sqrt(i_a^2 + i_b^2)`` is averaged over the 20 ms before the loss, near the pull-out load angle.
The ramp makes the dynamic figure a little high (the load grows while the rotor slips its first step): 10 mN*m at
a 0.2 s ramp for the 17HS4401, 2 mN*m at 1.5 s.

Steady pull-out (:func:`steady_point`), per driver preset (``config/driver_<name>.yaml``, docs/drivers.md): the
largest constant load the motor carries for ``STEADY_HOLD`` after it rose to its value over 20 ms, by bisection;
the delay of the slip at the smallest load that slipped tells an overload (at once) from an oscillation that grew
(mid-band instability: the ramp figure then overstates what the motor holds). The motor presets' own driver
parameters are the ``averaged_p`` driver.

Analytic limit: the current loop at constant speed (:func:`regulated_current`). The averaged regulator
``v = (R + L/tau) i_ref - (L/tau) i + c E`` against the phase ``v = (R + j Nr omega L) i + E`` settles, in the
rotor frame, to a current that lags its reference by ``atan(Nr omega L / (R + L/tau))`` and loses
``(1 - c) E / (R + L/tau + j Nr omega L)`` to the back-EMF the chopper does not feed forward (``c = 0`` for both
presets: the electrical damping); once the regulator asks for more than the supply, the clamp passes only its
describing function's share of the fundamental. The largest torque-axis current over the load angle
(:func:`pullout_current`, at :func:`pullout_load_angle`, beyond pi/2 by the loop's lag) times ``Km``, less viscous
``D omega`` and Coulomb friction, is the analytic limit; the corner speed is where the regulator's voltage at that
angle reaches the supply. Below the corner the dynamic curve follows it to within the ramp's bias and the detent
(which the limit leaves out); above it as well, the clamp's harmonics aside (``test/test_pullout.py``).

Upper bound: the current phasor that maximises the torque under ``|E + Z I| <= 4 V / pi`` (a square wave's
fundamental, ``Z = R + j Nr omega L``), whatever the regulator: ``I cos(phi) = (4 V |Z| / pi - E R) / |Z|^2``,
clamped to the current limit (:func:`square_wave_current_bound`). The in-phase formula of REFERENCE §3,
``V = sqrt((I R + Km omega)^2 + (Nr omega L I)^2)`` (:func:`voltage_limited_current`, the current in phase with
the back-EMF), is a lower bound on the current amplitude above the corner.
"""

from __future__ import annotations

import argparse
import copy
import functools
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from prosthesis_base.errors import ConfigError
from prosthesis_base.params import replace
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.stepper.drive import StepperDrive
from prosthesis_sim.models.stepper.loop import (
    pullout_current,
    pullout_load_angle,
    regulated_current,
    regulator_saturates,
    voltage_limited_current,
)
from prosthesis_sim.models.stepper.params import StepperParams
from prosthesis_sim.models.stepper.presets import (
    DEFAULT_DRIVER,
    DRIVER_PRESETS,
    driver_preset_values,
    motor_presets,
    stepper_preset,
    with_driver,
)
from prosthesis_sim.models.stepper.rates import holding_torque

PRESETS = motor_presets()
PULLOUT_LOAD_ANGLE = -0.5 * math.pi  #: electrical load angle of the largest torque (rotor lagging)
MACRO_STEP = 1e-3  #: [s]
LOAD_TOP_FACTOR = 1.1  #: the load ramp ends at this times Km I_limit, plus the detent amplitude
SPEED_SPAN = (0.03, 1.1)  #: speed grid as fractions of the no-current speed V / Km
TOP_MARGIN = 1.05  #: the speed grid ends this far beyond the analytic zero-torque speed
SQUARE_WAVE_FUNDAMENTAL = 4.0 / math.pi  #: fundamental of a +-1 square wave
STEADY_HOLD = 0.3  #: [s] a held load must be carried this long after it reached its value
CURRENT_WINDOW = 20  #: macro steps before the loss of steps over which the current amplitude is averaged


@dataclass(frozen=True)
class PulloutPoint:
    """One speed of the curve (SI units)."""

    speed: float  #: rotor speed [rad/s]
    step_rate: float  #: full steps per second
    pullout_torque: float  #: external load at which the dynamic model lost steps [N*m] (inf: carried the ramp)
    current_amplitude: float  #: mean sqrt(i_a^2 + i_b^2) over the 20 ms before the loss [A] (NaN: lost unloaded)
    analytic_current: float  #: amplitude of :func:`regulated_current` at :func:`pullout_load_angle` [A]
    in_phase_current: float  #: :func:`voltage_limited_current`: the current in phase with the back-EMF [A]
    analytic_torque: float  #: Km pullout_current - D omega - T_coulomb: the analytic pull-out limit [N*m]
    upper_bound: float  #: Km square_wave_current_bound - D omega - T_coulomb [N*m]


@dataclass(frozen=True)
class PulloutCurve:
    """The dynamic pull-out curve of one preset with its analytic bounds."""

    preset: str
    motor: StepperParams
    driver: DriverParams
    points: tuple[PulloutPoint, ...]

    @property
    def corner_speed(self) -> float:
        """Highest rotor speed at which the current loop still has the voltage for its reference at pull-out [rad/s]."""
        return corner_speed(self.motor, self.driver)


def friction_torque(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """The motor's own mechanical loss torque at speed ``omega`` [N*m]: viscous ``D omega`` and Coulomb friction.
    (The chopper's electrical damping is not a friction here: :func:`regulated_current` carries it, as the current
    the uncompensated back-EMF takes from the loop.)"""
    del driver
    return motor.viscous_friction * abs(omega) + motor.coulomb_friction


def pullout_torque_limit(motor: StepperParams, driver: DriverParams, current: float, omega: float) -> float:
    """External load the motor carries with torque-axis current ``current`` at speed ``omega`` [N*m]."""
    return holding_torque(motor, current, PULLOUT_LOAD_ANGLE) - friction_torque(motor, driver, omega)


def analytic_pullout_torque(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """The analytic pull-out limit [N*m]: ``Km`` times :func:`pullout_current` (the current loop's largest
    torque-axis current at speed ``omega``) less viscous and Coulomb friction."""
    return pullout_torque_limit(motor, driver, pullout_current(motor, driver, omega), omega)


def square_wave_current_bound(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """Largest in-phase current ``I cos(phi)`` [A] with a square-wave fundamental and a lagging current (module doc)."""
    w = abs(omega)
    r = motor.phase_resistance
    z = math.hypot(r, motor.rotor_teeth * w * motor.phase_inductance)
    in_phase = (SQUARE_WAVE_FUNDAMENTAL * driver.supply_voltage * z - motor.torque_constant * w * r) / (z * z)
    return max(0.0, min(in_phase, driver.current_limit))


def corner_speed(motor: StepperParams, driver: DriverParams) -> float:
    """Highest speed at which the current loop's regulator voltage at the pull-out load angle stays within the
    supply [rad/s] (bisection; :func:`regulator_saturates`): below it the loop sets the current (lagging, less the
    back-EMF's share), above it the supply clamp does. ``inf`` if it never saturates before ``2 V / Km``."""
    def saturates(w: float) -> bool:
        return regulator_saturates(motor, driver, w, pullout_load_angle(motor, driver, w))

    lo, hi = 0.0, 2.0 * driver.supply_voltage / motor.torque_constant
    if not saturates(hi):
        return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if saturates(mid):
            hi = mid
        else:
            lo = mid
    return lo


def zero_torque_speed(motor: StepperParams, driver: DriverParams) -> float:
    """Speed above which the analytic pull-out limit carries no load [rad/s] (bisection up to ``2 V / Km``)."""
    lo, hi = 0.0, 2.0 * driver.supply_voltage / motor.torque_constant
    if analytic_pullout_torque(motor, driver, hi) > 0.0:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if analytic_pullout_torque(motor, driver, mid) > 0.0:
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
    return PulloutPoint(
        speed=omega, step_rate=omega / motor.full_step, pullout_torque=pullout,
        current_amplitude=sum(amplitudes) / len(amplitudes) if pullout > 0.0 else math.nan,
        analytic_current=abs(regulated_current(motor, drv, omega, pullout_load_angle(motor, drv, omega))),
        in_phase_current=voltage_limited_current(motor, drv, omega),
        analytic_torque=analytic_pullout_torque(motor, drv, omega),
        upper_bound=pullout_torque_limit(motor, drv, square_wave_current_bound(motor, drv, omega), omega))


@dataclass(frozen=True)
class SteadyPoint:
    """The load the motor holds steadily at one speed with one driver (SI units)."""

    speed: float  #: rotor speed [rad/s]
    held_load: float  #: largest constant load held for the whole hold time without losing a step [N*m]
    ramp_pullout: float  #: the ramp figure of :func:`measure_point` with the same driver [N*m]
    slip_delay: float  #: time from full load to the slip, at the smallest load that slipped [s] (inf: none did)
    #: a load lighter than the bisection's held one that slipped [N*m] (NaN: none of :data:`LIGHTER_LOADS` did);
    #: ``held_load`` is then the heaviest lighter one that held
    light_load_slip: float = math.nan

    @property
    def oscillating(self) -> bool:
        """The motor slipped under a constant load it first carried: an oscillation grew (mid-band instability)
        rather than the load exceeding the torque (``slip_delay`` beyond :data:`OVERLOAD_SLIP_DELAY`)."""
        return math.isfinite(self.slip_delay) and self.slip_delay > OVERLOAD_SLIP_DELAY


#: a slip later than this after the load reached its value is an oscillation that grew, not an overload [s]
OVERLOAD_SLIP_DELAY = 0.05
#: sub-step of the averaged regulator in the steady analysis [s]: the node's 70 us holds the micro-step references
#: for a sub-step, a lag that costs 13 % of the held load at 80 rad/s (docs/drivers.md)
ANALYSIS_SUBSTEP = 5e-6
LIGHTER_LOADS = (0.75, 0.5, 0.25)  #: fractions of the bisected held load checked to hold as well
STEADY_BISECTIONS = 10  #: halvings of the load bracket ``[0, load_top]`` (0.3 mN*m for the 17HS4401)


@dataclass(frozen=True)
class RunUp:
    """The unloaded part of a :func:`slip_time` run (acceleration ramp, then ``settle_time``): the same whatever
    load follows, so :func:`steady_point` simulates it once and every load of its bisection starts from a copy."""

    drive: StepperDrive
    """The drive at the end of the run-up (never advanced further: a run copies it)."""
    unloaded: int
    """Its macro steps."""
    lost_at: int | None
    """The macro step at which it lost steps unloaded, if it did."""

    @staticmethod
    def of(motor: StepperParams, driver: DriverParams, omega: float, hold_time: float = STEADY_HOLD,
           rise_time: float = 0.02, settle_time: float = 0.05) -> RunUp:
        drv = replace(driver, max_speed=max(driver.max_speed, omega))
        drive = StepperDrive(motor, drv)
        unloaded = math.ceil(omega / drv.max_acceleration / MACRO_STEP) + math.ceil(settle_time / MACRO_STEP)
        rise, hold = math.ceil(rise_time / MACRO_STEP), math.ceil(hold_time / MACRO_STEP)
        drive.command(omega * (MACRO_STEP * (unloaded + rise + hold) + 1.0), omega)  # never reached within the run
        for k in range(unloaded):
            if drive.advance(MACRO_STEP, -0.0).lost_steps:  # -0.0: the load term's value before it rises
                return RunUp(drive, unloaded, k)
        return RunUp(drive, unloaded, None)


def slip_time(motor: StepperParams, driver: DriverParams, omega: float, load: float, hold_time: float = STEADY_HOLD,
              rise_time: float = 0.02, settle_time: float = 0.05, run_up: RunUp | None = None) -> float:
    """Run at constant speed ``omega``: unloaded through the acceleration ramp and ``settle_time``, then a load
    rising to ``load`` over ``rise_time`` and held for ``hold_time``. Returns the time after the load reached its
    value at which steps were lost (negative: before; ``inf``: held to the end). ``run_up``: the unloaded part
    already simulated with these arguments (:class:`RunUp`)."""
    start = run_up or RunUp.of(motor, driver, omega, hold_time, rise_time, settle_time)
    unloaded = start.unloaded
    rise, hold = math.ceil(rise_time / MACRO_STEP), math.ceil(hold_time / MACRO_STEP)
    if start.lost_at is not None:
        return (start.lost_at + 1 - unloaded - rise) * MACRO_STEP
    drive = copy.deepcopy(start.drive)
    for k in range(unloaded, unloaded + rise + hold):
        applied = load * min(1.0, (k + 1 - unloaded) / rise)
        if drive.advance(MACRO_STEP, -applied).lost_steps:
            return (k + 1 - unloaded - rise) * MACRO_STEP
    return math.inf


def steady_point(motor: StepperParams, driver: DriverParams, omega: float, hold_time: float = STEADY_HOLD,
                 ramp_time: float = 0.5) -> SteadyPoint:
    """The held load at ``omega`` (:func:`held_load`) beside the ramp figure of :func:`measure_point`; the averaged
    regulator's sub-step refined to :data:`ANALYSIS_SUBSTEP`. A pure function of its arguments, kept per process
    (the same point asked again, defaults spelled out or not, is not simulated again)."""
    return _steady_point(motor, driver, float(omega), float(hold_time), float(ramp_time))


@functools.lru_cache(maxsize=1024)
def _steady_point(motor: StepperParams, driver: DriverParams, omega: float, hold_time: float,
                  ramp_time: float) -> SteadyPoint:
    driver = analysis_driver(driver)
    ramp = measure_point(motor, driver, omega, ramp_time).pullout_torque
    held, delay, light_load_slip = _bisect_held(motor, driver, omega, hold_time)
    return SteadyPoint(omega, held, ramp, delay, light_load_slip)


def held_load(motor: StepperParams, driver: DriverParams, omega: float, hold_time: float = STEADY_HOLD) -> float:
    """:attr:`SteadyPoint.held_load` of :func:`steady_point` alone (the sweep's limit needs no ramp figure) [N*m]."""
    return _bisect_held(motor, analysis_driver(driver), omega, hold_time)[0]


def analysis_driver(driver: DriverParams) -> DriverParams:
    """``driver`` with the averaged regulator's sub-step refined to :data:`ANALYSIS_SUBSTEP`."""
    return replace(driver, substep=min(driver.substep, ANALYSIS_SUBSTEP))


def _bisect_held(motor: StepperParams, driver: DriverParams, omega: float, hold_time: float
                 ) -> tuple[float, float, float]:
    """The held load at ``omega`` by bisection on :func:`slip_time` (zero if the motor loses steps unloaded), the
    slip delay at the smallest load that slipped and the lighter load that slipped (the fields of
    :class:`SteadyPoint` but the ramp figure)."""
    top = LOAD_TOP_FACTOR * holding_torque(motor, driver.current_limit, PULLOUT_LOAD_ANGLE) + motor.detent_torque
    run_up = RunUp.of(motor, driver, omega, hold_time)

    def slip(load: float) -> float:
        return slip_time(motor, driver, omega, load, hold_time, run_up=run_up)

    delay = slip(0.0)
    if math.isfinite(delay):
        return 0.0, delay, math.nan
    lo, hi = 0.0, top
    for _ in range(STEADY_BISECTIONS):
        mid = 0.5 * (lo + hi)
        t = slip(mid)
        if math.isfinite(t):
            hi, delay = mid, t
        else:
            lo = mid
    # the bisection assumes every lighter load holds: check some, lightest first; below the lightest that slipped
    # (the heavier ones then need no run), the heaviest that held is the figure (zero if the lightest slipped)
    held: list[float] = []
    for f in sorted(LIGHTER_LOADS):
        if math.isfinite(slip(f * lo)):
            return (max(held) * lo if held else 0.0), delay, f * lo
        held.append(f)
    return lo, delay, math.nan


def steady_speeds(driver: DriverParams, points: int) -> list[float]:
    """``points`` speeds from ``max_speed / points`` to the driver's ``max_speed``."""
    return [float(w) for w in np.linspace(driver.max_speed / points, driver.max_speed, points)]


def steady_curve(preset: str, driver_name: str, speeds: Sequence[float], hold_time: float = STEADY_HOLD,
                 ramp_time: float = 0.5) -> tuple[str, tuple[SteadyPoint, ...]]:
    """The steady pull-out of a motor preset (the motor alone) with a driver preset (``config/driver_<name>``)."""
    motor, driver = motor_alone(preset)
    drv = with_driver(driver, driver_name)
    return driver_name, tuple(steady_point(motor, drv, w, hold_time, ramp_time) for w in speeds)


def steady_report(preset: str, name: str, points: Sequence[SteadyPoint]) -> list[str]:
    lines = [f"{preset} with driver {name}: steady pull-out (held {STEADY_HOLD:g} s) beside the ramp figure",
             f"{'speed':>7} {'held':>8} {'ramp':>8} {'held/ramp':>9} {'slip after':>10}  note",
             f"{'rad/s':>7} {'N*m':>8} {'N*m':>8} {'':>9} {'s':>10}"]
    for p in points:
        ratio = f"{p.held_load / p.ramp_pullout:9.3f}" if 0.0 < p.ramp_pullout < math.inf else f"{'-':>9}"
        note = ("loses steps unloaded" if p.held_load == 0.0 and math.isnan(p.light_load_slip) else
                f"slips at the lighter {p.light_load_slip:.4f} N*m (unstable at light load)"
                if math.isfinite(p.light_load_slip) else
                "oscillation grows under the load above this (mid-band instability)" if p.oscillating else "")
        delay = f"{p.slip_delay:10.3f}" if math.isfinite(p.slip_delay) else f"{'-':>10}"
        lines.append(f"{p.speed:7.1f} {p.held_load:8.4f} {p.ramp_pullout:8.4f} {ratio} {delay}  {note}")
    top = max(p.speed for p in points)
    lines.append(f"viscous friction is assumed: each 1e-4 N*m*s/rad of D moves these figures by 1e-4 * speed "
                 f"({1e-4 * top * 1e3:.1f} mN*m at {top:g} rad/s)")
    return lines


def motor_alone(preset: str) -> tuple[StepperParams, DriverParams]:
    """A motor preset with an ideal gear (``gear_efficiency`` 1): the curve of the motor, not of its gearhead."""
    motor, driver = stepper_preset(preset)
    return replace(motor, gear_efficiency=1.0, gear_backdrive_efficiency=1.0), driver


def speed_grid(motor: StepperParams, driver: DriverParams, points: int) -> list[float]:
    """``points`` speeds from 3 % of the no-current speed ``V / Km`` (where the back-EMF alone uses the supply) to
    110 % of it, or to 5 % beyond the speed where the analytic limit no longer carries the motor's own friction."""
    top = min(SPEED_SPAN[1] * driver.supply_voltage / motor.torque_constant,
              TOP_MARGIN * zero_torque_speed(motor, driver))
    return [float(w) for w in np.linspace(SPEED_SPAN[0] * driver.supply_voltage / motor.torque_constant, top, points)]


def curve(preset: str, points: int = 16, ramp_time: float = 0.5, speeds: Sequence[float] | None = None
          ) -> PulloutCurve:
    """The dynamic pull-out curve of a motor preset (``config/motor_<preset>.yaml``), the motor alone: the load acts
    on its shaft through an ideal gear (the design sweep applies the gear's efficiency itself)."""
    motor, driver = motor_alone(preset)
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
                     f"analytic current-loop limit (detent amplitude {m.detent_torque * 1e3:g} mN*m); above it the "
                     "supply clamps the regulator, and the square-wave bound is an upper one")
    return lines


def plot(path: Path, curves: Sequence[PulloutCurve],
         steady: dict[str, list[tuple[str, tuple[SteadyPoint, ...]]]] | None = None) -> None:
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
        analytic = [max(0.0, analytic_pullout_torque(m, d, x)) for x in fine]
        upper = [max(0.0, pullout_torque_limit(m, d, square_wave_current_bound(m, d, x), x)) for x in fine]
        top.plot(fine, analytic, "b-", label="analytic limit (current loop at speed)")
        top.plot(fine, upper, "b:", label="square-wave, lagging-current bound")
        finite = np.isfinite(dyn)
        top.plot(w[finite], dyn[finite], "ko", label="dynamic model: lost steps")
        if (~finite).any():
            top.plot(w[~finite], np.zeros(int((~finite).sum())), "k^", label="carried the whole ramp")
        if math.isfinite(c.corner_speed):
            top.axvline(c.corner_speed, color="tab:gray", ls="--", lw=1, label=f"corner {c.corner_speed:.0f} rad/s")
        for name, points in (steady or {}).get(c.preset, []):
            top.plot([p.speed for p in points], [p.held_load for p in points], "s-", ms=4, lw=1,
                     label=f"held steadily, driver {name}")
        top.set_ylabel("pull-out load torque [N*m]")
        top.set_title(f"{c.preset}: {c.driver.supply_voltage:g} V, {c.driver.current_limit:g} A")
        sec = top.secondary_xaxis("top", functions=(lambda x, fs=m.full_step: x / fs,
                                                    lambda s, fs=m.full_step: s * fs))
        sec.set_xlabel("full steps per second")
        top.grid(True, alpha=0.3)
        top.legend(fontsize=7)
        top.set_ylim(bottom=0)
        bottom.plot(fine, [abs(regulated_current(m, d, x, pullout_load_angle(m, d, x))) for x in fine], "b-",
                    label="current loop at the pull-out angle")
        bottom.plot(fine, [voltage_limited_current(m, d, x) for x in fine], "b:",
                    label="in phase with the back-EMF (voltage_limited_current)")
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
    parser.add_argument("--presets", nargs="+", default=list(PRESETS), dest="motor_presets",
                        help="motor presets (default: %(default)s)")
    parser.add_argument("--points", type=int, default=16, help="speeds per preset (default 16)")
    parser.add_argument("--ramp-time", type=float, default=0.5, help="load ramp duration [s] (default 0.5)")
    parser.add_argument("--drivers", nargs="+", default=list(DRIVER_PRESETS),
                        help="driver presets of the steady pull-out (config/driver_<name>.yaml; default: %(default)s)")
    parser.add_argument("--steady-points", type=int, default=8,
                        help="speeds of the steady pull-out, up to the driver's max_speed (default 8; 0: none)")


def run(args: argparse.Namespace) -> int:
    import sys

    if args.points < 2 or not args.ramp_time > 0.0 or args.steady_points < 0:
        print("prosthesis design pullout: --points must be >= 2, --ramp-time > 0, --steady-points >= 0",
              file=sys.stderr)
        return 2
    for name in args.drivers:
        try:
            driver_preset_values(name)
        except ConfigError as exc:
            print(f"prosthesis design pullout: --drivers: {exc}", file=sys.stderr)
            return 2
    curves = [curve(p, args.points, args.ramp_time) for p in args.motor_presets]
    for c in curves:
        print(f"ramp curve with driver {DEFAULT_DRIVER} (the motor preset's own driver parameters)")
        for line in report(c):
            print(line)
    steady: dict[str, list[tuple[str, tuple[SteadyPoint, ...]]]] = {}
    for c in curves if args.steady_points > 0 else []:
        speeds = steady_speeds(c.driver, args.steady_points)
        steady[c.preset] = [steady_curve(c.preset, name, speeds, ramp_time=args.ramp_time) for name in args.drivers]
        for name, points in steady[c.preset]:
            for line in steady_report(c.preset, name, points):
                print(line)
    plot(args.output, curves, steady)
    print(f"wrote {args.output}")
    return 0
