"""Steady pull-out per driver preset against an independent model of eq. (1) with its own chopper.

The independent model below shares no code with the product: its own step command (constant acceleration, then
constant speed), its own micro-step table, its own chopper state machine (times of the next switch instead of
timers), exact exponential integration of each phase over a step with the back-EMF held, and semi-implicit Euler
for the shaft. For the averaged regulator it applies ``v = R i_ref + (L/tau)(i_ref - i)`` clamped to the supply.
At every 10 rad/s from 10 to 80 rad/s it finds the held load by the same bisection rule; the held load of
:func:`~prosthesis_sim.design.pullout.steady_point` (what ``prosthesis design pullout`` prints) must agree within 5 %.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from doc_figures import assert_quoted

from prosthesis_base.params import replace
from prosthesis_sim.design import pullout
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.stepper.drive import StepperDrive
from prosthesis_sim.models.stepper.params import StepperParams
from prosthesis_sim.models.stepper.presets import DRIVER_PRESETS, with_driver

SPEEDS = tuple(10.0 * k for k in range(1, 9))  #: 10-80 rad/s
COUNTERPARTS = ("averaged_p", "chopper_fast", "a4988")  #: presets the independent model has
STEP = 0.25e-6  #: the independent model's time step [s]
TOLERANCE = 0.05
PRESET = "nema17_17hs4401"
DRIVERS = "docs/drivers.md"


@numba.njit(cache=True)
def _run(p: tuple[float, ...], mode: int, fast_share: float, auto: bool, omega: float, load: float,
         t_load: float, rise: float, hold: float) -> bool:  # pragma: no cover - compiled
    """Whether the motor holds ``load`` to the end (True) or slips (False). ``mode``: 0 averaged regulator,
    1 fixed-off-time chopper."""
    R, L, km, nr, D, tc, td, J, vs, cur, micro_per_full, acc, t_off, t_blank, tau = p
    ia, ib, th, om, t = cur, 0.0, 0.0, 0.0, 0.0
    t_acc = omega / acc
    micro = 0.5 * math.pi / (nr * micro_per_full)
    # chopper per phase: on (True) / off, when the current on-time began, when the off-time ends, when its fast
    # part ends, whether the phase is open, its drive direction, and whether its last reference step fell; arrays
    # allocated once (a list built per step costs more than the step's arithmetic)
    on = np.ones(2, dtype=np.bool_)
    on_since = np.zeros(2)
    off_end = np.zeros(2)
    fast_end = np.zeros(2)
    opened = np.zeros(2, dtype=np.bool_)
    direction = np.ones(2)
    fell = np.zeros(2, dtype=np.bool_)
    ref = np.array([cur, 0.0])
    new = np.empty(2)  # the references of a new micro-step
    e = np.empty(2)  # the back-EMFs
    i = np.empty(2)  # the phase currents
    k_last = 0
    t_end = t_load + rise + hold
    decay = math.exp(-R * STEP / L)
    while t < t_end:
        cmd = 0.5 * acc * t * t if t < t_acc else 0.5 * acc * t_acc * t_acc + omega * (t - t_acc)
        k = math.floor(cmd / micro + 0.5)
        if k != k_last:
            phi = k * math.pi / (2.0 * micro_per_full)
            new[0], new[1] = cur * math.cos(phi), cur * math.sin(phi)
            for j in range(2):
                if abs(abs(new[j]) - abs(ref[j])) > 1e-12:
                    fell[j] = abs(new[j]) < abs(ref[j])
                if abs(new[j]) > 1e-12 and math.copysign(1.0, new[j]) != direction[j]:
                    direction[j] = math.copysign(1.0, new[j])
                    on[j], on_since[j], opened[j] = True, t, False
                ref[j] = new[j] if abs(new[j]) > 1e-12 else 0.0
            k_last = k
        x = nr * th
        e[0], e[1] = -km * om * math.sin(x), km * om * math.cos(x)
        i[0], i[1] = ia, ib
        for j in range(2):
            if mode == 0:
                v = R * ref[j] + (L / tau) * (ref[j] - i[j])
                v = min(vs, max(-vs, v))
            elif opened[j]:
                v = 0.0
            elif on[j]:
                v = direction[j] * vs
            elif t < fast_end[j]:
                v = -direction[j] * vs
            else:
                v = 0.0
            if mode == 1 and opened[j]:
                i[j] = 0.0
            else:
                i[j] = i[j] * decay + (v - e[j]) / R * (1.0 - decay)
        tl = 0.0 if t < t_load else load * min(1.0, (t - t_load) / rise)
        torque = km * (i[1] * math.cos(x) - i[0] * math.sin(x)) - td * math.sin(4.0 * x) - D * om - tl
        if om > 0.0:
            torque -= tc
        elif om < 0.0:
            torque += tc
        om += STEP * torque / J
        th += STEP * om
        t += STEP
        ia, ib = i[0], i[1]
        if mode == 1:
            for j in range(2):
                if on[j]:
                    if t - on_since[j] >= t_blank and direction[j] * i[j] >= abs(ref[j]):
                        share = fast_share if (not auto or fell[j]) else 0.0
                        on[j], off_end[j], fast_end[j] = False, t + t_off, t + share * t_off
                elif t >= off_end[j]:
                    on[j], on_since[j], opened[j] = True, t, False
                elif direction[j] * i[j] <= 0.0:
                    opened[j] = True
            ia, ib = (0.0 if opened[0] else i[0]), (0.0 if opened[1] else i[1])
        if abs(nr * th - k_last * math.pi / (2.0 * micro_per_full)) > math.pi:
            return False
    return True


def independent_held_load(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """The held load of the independent model, by the product's bisection rule (bracket, halvings, timings)."""
    fast_share = {"slow": 0.0, "fast": 1.0}.get(driver.decay, driver.fast_decay_fraction)
    mode = 0 if driver.chopper == "averaged" else 1
    p = (motor.phase_resistance, motor.phase_inductance, motor.torque_constant, float(motor.rotor_teeth),
         motor.viscous_friction, motor.coulomb_friction, motor.detent_torque, motor.total_inertia,
         driver.supply_voltage, driver.current_limit, float(driver.microsteps), driver.max_acceleration,
         driver.off_time, driver.blanking_time, driver.current_loop_time_constant)
    t_load = omega / driver.max_acceleration + 0.05

    def holds(load: float) -> bool:
        return bool(_run(p, mode, fast_share, driver.decay == "auto_mixed", omega, load, t_load, 0.02,
                         pullout.STEADY_HOLD))

    if not holds(0.0):
        return 0.0
    lo, hi = 0.0, pullout.LOAD_TOP_FACTOR * motor.torque_constant * driver.current_limit + motor.detent_torque
    for _ in range(pullout.STEADY_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    held_lighter = [f for f in pullout.LIGHTER_LOADS if holds(f * lo)]
    if len(held_lighter) == len(pullout.LIGHTER_LOADS):
        return lo
    lightest_slip = min(f for f in pullout.LIGHTER_LOADS if f not in held_lighter)
    return max((f * lo for f in held_lighter if f < lightest_slip), default=0.0)


@pytest.fixture(scope="module")
def printed() -> dict[str, list[str]]:
    """What `prosthesis design pullout --presets nema17_17hs4401` prints as the steady pull-out of each driver
    preset (its default 8 speeds: 10-80 rad/s), line by line."""
    return {name: pullout.steady_report(PRESET, *pullout.steady_curve(PRESET, name, SPEEDS))
            for name in DRIVER_PRESETS}


def held_column(lines: list[str]) -> list[tuple[float, str, str]]:
    """(speed, held load as printed, note) of each row of :func:`pullout.steady_report`."""
    rows = [line.split(maxsplit=5) for line in lines[3:3 + len(SPEEDS)]]
    return [(float(r[0]), r[1], r[5] if len(r) > 5 else "") for r in rows]


def test_the_pullout_command_s_steady_speeds_are_10_to_80_rad_s() -> None:
    _, driver = pullout.motor_alone(PRESET)
    assert tuple(pullout.steady_speeds(driver, 8)) == pytest.approx(SPEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("name", COUNTERPARTS)
def test_held_pullout_agrees_with_an_independent_model_within_5_percent(name: str, printed: dict[str, list[str]]
                                                                        ) -> None:
    motor, driver = pullout.motor_alone(PRESET)
    drv = with_driver(driver, name)
    for omega, figure, _ in held_column(printed[name]):
        product = float(figure)
        independent = independent_held_load(motor, drv, omega)
        scale = max(product, independent)  # zero only if both hold nothing (unstable at light load)
        assert abs(product - independent) <= TOLERANCE * scale, (
            f"{name} at {omega} rad/s: held {product:.4f} N*m by design pullout, {independent:.4f} N*m by the "
            "independent model")
    assert float(held_column(printed[name])[0][1]) > 0.2, f"{name}: at 10 rad/s the motor holds most of its torque"


@pytest.mark.slow
def test_the_drivers_page_states_the_steady_pullout_design_pullout_prints(printed: dict[str, list[str]]) -> None:
    """The table of docs/drivers.md, cell by cell as the command prints it (4 decimals), with its notes."""
    columns = {name: held_column(printed[name]) for name in DRIVER_PRESETS}
    notes = {"unstable at light load": " (unstable at light load)", "oscillation grows": " (oscillation)"}
    for k, omega in enumerate(SPEEDS):
        cells = []
        for name in DRIVER_PRESETS:
            _, figure, note = columns[name][k]
            cells.append(figure + "".join(v for key, v in notes.items() if key in note))
        assert_quoted(DRIVERS, f"| {omega:.0f} | " + " | ".join(cells) + " |")


def fast_decay_ripple(motor: StepperParams, driver: DriverParams, current: float) -> float:
    """Peak-to-peak ripple of a fast-decay chopper at standstill [A]: the off-time at ``-(V + R I)`` (linear)."""
    return (driver.supply_voltage + motor.phase_resistance * current) * driver.off_time / motor.phase_inductance


def test_fast_decay_chopper_at_standstill_carries_its_threshold_less_half_the_ripple() -> None:
    """A peak-current chopper regulates the top of a triangle: its mean is half the ripple below the threshold."""
    motor, driver = pullout.motor_alone("nema17_17hs4401")
    drv = with_driver(driver, "chopper_fast")
    drive = StepperDrive(motor, drv)
    for _ in range(5):
        drive.advance(1e-3, 0.0)
    samples = []
    for _ in range(20):
        drive.advance(1e-4, 0.0)
        samples.append(drive.state.i_a)
    ripple = fast_decay_ripple(motor, drv, drv.current_limit)
    expected = drv.current_limit - 0.5 * ripple
    mean = sum(samples) / len(samples)
    assert abs(mean - expected) < 0.25 * ripple, f"mean {mean:.4f} A, threshold less half the ripple {expected:.4f}"
    assert max(samples) <= drv.current_limit + 0.01 and min(samples) >= drv.current_limit - ripple - 0.01


def test_fast_decay_chopper_holds_what_the_averaged_regulator_holds_at_low_speed() -> None:
    """With voltage to spare both regulate the phase currents: the chopper holds what the averaged regulator does
    at the chopper's mean current (its threshold less half the ripple)."""
    motor, driver = pullout.motor_alone("nema17_17hs4401")
    chopper = with_driver(driver, "chopper_fast")
    mean = chopper.current_limit - 0.5 * fast_decay_ripple(motor, chopper, chopper.current_limit)
    averaged = replace(with_driver(driver, "averaged_p"), current_limit=mean)
    for omega in (5.0, 10.0):
        held_averaged = pullout.steady_point(motor, averaged, omega).held_load
        held_chopper = pullout.steady_point(motor, chopper, omega).held_load
        assert abs(held_chopper - held_averaged) <= 0.03 * held_averaged, (
            f"at {omega} rad/s the fast-decay chopper holds {held_chopper:.4f} N*m, the averaged regulator at "
            f"{mean:.3f} A {held_averaged:.4f}")


def test_a_load_above_the_held_one_slips_and_the_held_one_does_not() -> None:
    motor, driver = pullout.motor_alone("nema17_17hs4401")
    drv = with_driver(driver, "a4988")
    point = pullout.steady_point(motor, drv, 40.0)
    assert 0.0 < point.held_load < math.inf
    assert math.isinf(pullout.slip_time(motor, drv, 40.0, point.held_load))
    assert math.isfinite(pullout.slip_time(motor, drv, 40.0, 1.05 * point.held_load))
