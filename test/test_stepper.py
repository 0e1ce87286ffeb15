"""Stepper motor physics (eq. 1): equilibria, holding torque, energy, pull-out, voltage limit, brake friction."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prosthesis_base.errors import ConfigError, ParameterError
from prosthesis_base.params import replace
from prosthesis_sim.design import tf
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.stepper import (
    StepperDrive,
    StepperParams,
    electromagnetic_torque,
    rhs,
    shaft_torque,
    stepper_preset,
    voltage_limited_current,
)

DT = 1e-3


def clean_motor() -> tuple[StepperParams, DriverParams]:
    """17HS4401 without Coulomb friction and detent, behind an ideal gear, fed by an ideal current source
    (back-EMF compensated) from 24 V (the preset ships 12 V, chosen on the design front; the voltage-limit tests
    below were derived for 24 V): the pure two-phase torque of eq. (1)."""
    motor, driver = stepper_preset("nema17_17hs4401")
    motor = replace(motor, coulomb_friction=0.0, detent_torque=0.0, gear_efficiency=1.0, gear_backdrive_efficiency=1.0)
    return motor, replace(driver, back_emf_compensation=1.0, supply_voltage=24.0)


def run(drive: StepperDrive, duration: float, load: float = 0.0, brake: float = 0.0) -> None:
    for _ in range(round(duration / DT)):
        drive.advance(DT, load, brake)


def test_phase_a_current_holds_theta_zero() -> None:
    motor, driver = clean_motor()
    i = driver.current_limit
    assert electromagnetic_torque(motor, i, 0.0, 0.0) == 0.0, "i_a = I, i_b = 0 exerts no torque at theta = 0"
    eps = 1e-4
    assert electromagnetic_torque(motor, i, 0.0, eps) < 0.0 < electromagnetic_torque(motor, i, 0.0, -eps), (
        "the magnetic spring must push the rotor back to theta = 0 (stable equilibrium)")
    drive = StepperDrive(motor, driver)
    run(drive, 0.02)
    assert drive.state.theta == 0.0 and drive.state.i_a == pytest.approx(i), "a held rotor must not drift"


def test_phase_b_current_moves_one_full_step_forward() -> None:
    motor, driver = clean_motor()
    driver = replace(driver, microsteps=1)
    drive = StepperDrive(motor, driver)
    drive.command(motor.full_step)
    run(drive, 0.15)
    st = drive.state
    assert (st.i_ref_a, st.i_ref_b) == (0.0, driver.current_limit), "one full step on energises phase B only"
    assert st.theta == pytest.approx(motor.full_step, abs=1e-6), (
        "i_b = I holds theta = pi/(2 Nr): one full step forward (positive = closing)")
    assert electromagnetic_torque(motor, 0.0, driver.current_limit, motor.full_step) == pytest.approx(0.0, abs=1e-12)


def test_holding_torque_follows_km_i_sin_of_load_angle() -> None:
    motor, driver = clean_motor()
    driver = replace(driver, microsteps=32)
    drive = StepperDrive(motor, driver)
    i = driver.current_limit
    # the brake clamps the rotor at theta = 0 while the command walks two full steps (pi electrical)
    for k in range(1, 65):
        drive.command(k * motor.full_step / 32)
        st = drive.advance(0.005, 0.0, brake_torque=10.0)
        assert st.theta == 0.0, "the brake (capacity far above the magnet's) holds the rotor bit-exactly"
        expected = -motor.torque_constant * i * math.sin(st.load_angle)
        assert st.torque == pytest.approx(expected, abs=1e-6 * motor.torque_constant * i), (
            f"torque at load angle {st.load_angle:.3f} rad must be -Km I sin(load angle)")
    assert st.load_angle == pytest.approx(-math.pi), "two full steps behind the command is pi electrical"


def test_energy_balance_closes_within_half_a_percent() -> None:
    motor, driver = stepper_preset("nema17_17hs4401")  # Coulomb friction and detent on
    drive = StepperDrive(motor, driver)
    drive.command(50 * motor.full_step, 40.0)
    for k in range(120):
        brake = 0.3 if 40 <= k < 45 else 0.0  # brake drags the moving rotor for 5 ms
        drive.advance(DT, -0.05, brake)
    e = drive.energy
    assert e.brake > 0.0 and e.coulomb > 0.0 and e.gear > 0.0 and e.copper > 0.0, (
        "every loss path must have been exercised")
    assert abs(e.residual) < 0.005 * e.electrical_in, (
        f"electrical in {e.electrical_in:.5g} J + load work must equal copper + friction + stored energy "
        f"(residual {e.residual:.3g} J)")


def ramped_load_hold(fraction: float) -> int:
    motor, driver = clean_motor()
    drive = StepperDrive(motor, driver)
    peak = motor.torque_constant * driver.current_limit
    for k in range(200):
        drive.advance(DT, -fraction * peak * min(1.0, k / 100))
    return drive.state.lost_steps


def test_holds_below_the_pull_out_torque() -> None:
    assert ramped_load_hold(0.95) == 0, "a load below Km*I is held at a load angle below pi/2"


def test_loses_steps_above_the_pull_out_torque() -> None:
    lost = ramped_load_hold(1.05)
    assert lost >= 4, "a load above the peak Km*I must pull the rotor out of step (the physics, not a flag)"
    assert lost % 4 == 0, "the rotor slips whole electrical turns: 4 full steps each"


def run_at_speed(speed: float, load: float) -> tuple[int, float]:
    """Run up to ``speed``, ramp an opposing load in, return lost steps and mean current amplitude."""
    motor, driver = clean_motor()
    driver = replace(driver, max_speed=200.0)
    drive = StepperDrive(motor, driver)
    drive.command(1e3, speed)
    n0 = round((speed / driver.max_acceleration + 0.01) / DT)
    amplitudes = []
    for k in range(n0 + 60):
        st = drive.advance(DT, -load * min(1.0, max(0.0, (k - n0) / 30)))
        if k > n0 + 30:
            amplitudes.append(math.hypot(st.i_a, st.i_b))
    return drive.state.lost_steps, sum(amplitudes) / len(amplitudes)


def pull_out_torque(speed: float) -> float:
    motor, driver = clean_motor()
    return tf.pull_out_torque(motor, replace(driver, max_speed=200.0), speed, iterations=7)


def test_available_current_falls_with_speed_per_voltage_limit() -> None:
    motor, driver = clean_motor()
    square = replace(driver, supply_voltage=driver.supply_voltage * 4 / math.pi)
    measured = []
    for speed in (90.0, 100.0, 110.0):  # beyond ~77 rad/s the 24 V supply limits the 1.7 A
        low = voltage_limited_current(motor, driver, speed)
        high = voltage_limited_current(motor, square, speed)
        # near pull-out the back-EMF is in phase with the current, the case the relation describes
        lost, amplitude = run_at_speed(speed, 0.9 * (motor.torque_constant * low - motor.viscous_friction * speed))
        assert lost == 0, "90 % of the voltage-limited torque must still run synchronously"
        assert 0.98 * low <= amplitude <= 1.02 * high, (
            f"at {speed} rad/s the current amplitude {amplitude:.3f} A must follow V = sqrt((IR + V_bemf)^2 + "
            f"(2 pi f L I)^2) with V between the supply {low:.3f} A and the clamped square wave's fundamental "
            f"4/pi V_s {high:.3f} A")
        measured.append(amplitude)
    assert measured[0] > measured[1] > measured[2], "less current is available the faster the motor turns"


def test_pull_out_torque_falls_with_speed() -> None:
    motor, driver = clean_motor()
    speeds = (40.0, 75.0, 85.0)
    torques = [pull_out_torque(w) for w in speeds]
    assert torques[0] > torques[1] > torques[2], f"pull-out torque {torques} must fall as speed rises"
    for w, t in zip(speeds, torques, strict=True):
        low = motor.torque_constant * voltage_limited_current(motor, driver, w) - motor.viscous_friction * w
        high = (motor.torque_constant * voltage_limited_current(
            motor, replace(driver, supply_voltage=driver.supply_voltage * 4 / math.pi), w)
            - motor.viscous_friction * w)
        assert 0.85 * low <= t <= 1.02 * high, (
            f"pull-out {t:.3f} N m at {w} rad/s must lie between the voltage-limited torques {low:.3f}..{high:.3f}")


def test_disabled_motor_carries_no_current_and_does_not_hold() -> None:
    motor, driver = clean_motor()
    drive = StepperDrive(motor, driver)
    drive.set_enabled(False)
    run(drive, 0.005)
    st = drive.state
    assert (st.i_a, st.i_b) == (0.0, 0.0), "de-energised coils carry no current (diodes block once at zero)"
    assert st.torque == 0.0 and not st.enabled
    run(drive, 0.02, load=0.01)
    assert drive.state.theta > motor.full_step, "without current there is no magnetic spring: the load turns it"
    assert drive.state.i_a == 0.0 and drive.state.i_b == 0.0, "back-EMF below the supply drives no current"
    drive.set_enabled(True)
    run(drive, 0.005)
    assert math.hypot(drive.state.i_a, drive.state.i_b) == pytest.approx(driver.current_limit, rel=1e-3)


def test_brake_below_capacity_holds_without_creep_or_chatter() -> None:
    motor, driver = stepper_preset("nema17_17hs4401")
    drive = StepperDrive(motor, driver)
    drive.set_enabled(False)
    run(drive, 0.005)
    thetas = set()
    for _ in range(50):
        st = drive.advance(DT, -0.4, brake_torque=0.5)
        thetas.add(st.theta)
        assert st.stuck and st.omega == 0.0, "a load below the brake capacity must not move the shaft"
    assert len(thetas) == 1, "stick friction holds bit-exactly: no creep, no chatter"
    run(drive, 0.01, load=-0.8, brake=0.5)
    assert drive.state.omega < 0.0, "a load whose back-driven share (eta_b |tau|) exceeds the capacity slips the brake"


def test_parameters_are_validated() -> None:
    with pytest.raises(ParameterError, match="mutual_inductance"):
        StepperParams(mutual_inductance=3e-3, phase_inductance=2.8e-3)
    with pytest.raises(ParameterError, match="rotor_inertia"):
        StepperParams(rotor_inertia=-1.0)
    with pytest.raises(ConfigError):
        stepper_preset("no_such_motor")


def test_presets_load_from_config_yaml() -> None:
    pm_motor, pm_driver = stepper_preset("pm48")
    assert pm_motor.rotor_teeth == 12 and 4 * pm_motor.rotor_teeth == 48, "48 steps/rev PM motor has Nr = 12"
    hy_motor, hy_driver = stepper_preset("nema17_17hs4401")
    assert hy_motor.rotor_teeth == 50 and hy_motor.phase_resistance == 1.5
    assert hy_driver.supply_voltage == 12.0 and pm_driver.current_limit > 0.0, (
        "the 17HS4401 preset runs at the 12 V of the design front (docs/design.md)")


def test_invalid_advance_inputs_are_refused() -> None:
    motor, driver = clean_motor()
    drive = StepperDrive(motor, driver)
    with pytest.raises(ValueError, match="brake_torque"):
        drive.advance(DT, 0.0, brake_torque=-1.0)
    with pytest.raises(ValueError, match="dt"):
        drive.advance(math.nan, 0.0)


# --- gear efficiency on the shaft (issue 13.6) ------------------------------------------------------------------


def geared(efficiency: float, backdrive: float) -> tuple[StepperParams, DriverParams]:
    motor, driver = clean_motor()
    return replace(motor, gear_efficiency=efficiency, gear_backdrive_efficiency=backdrive), driver


def test_motor_driving_through_the_gear_supplies_load_over_efficiency() -> None:
    load, speed = 0.1, 5.0
    torques = {}
    for eta in (1.0, 0.729):
        motor, driver = geared(eta, 0.7 if eta < 1.0 else 1.0)
        drive = StepperDrive(motor, driver)
        drive.command(1e3, speed)
        samples = []
        for k in range(300):
            st = drive.advance(DT, -load)
            if k >= 100:
                samples.append(st.torque)
        torques[eta] = sum(samples) / len(samples)
    viscous = motor.viscous_friction * speed
    assert torques[1.0] == pytest.approx(load + viscous, rel=0.01), "ideal gear: the magnet supplies the load"
    assert torques[0.729] == pytest.approx(load / 0.729 + viscous, rel=0.01), (
        "a motor driving the load through a gear of efficiency eta supplies |tau_load|/eta")


def test_back_driven_gear_passes_only_its_backdrive_efficiency() -> None:
    load, duration = 0.05, 0.01
    motor, driver = geared(0.729, 0.702)
    drive = StepperDrive(motor, driver)
    drive.set_enabled(False)
    run(drive, 0.005)  # the freewheeling currents die out
    assert drive.state.omega == 0.0
    run(drive, duration, load=load)
    # J domega/dt = eta_b tau - D omega from rest
    terminal = 0.702 * load / motor.viscous_friction
    expected = terminal * -math.expm1(-motor.viscous_friction * duration / motor.total_inertia)
    assert drive.state.omega == pytest.approx(expected, rel=0.02), (
        "the load turning an unpowered motor through the gear arrives with the back-driven efficiency eta_b")


def test_self_locking_gear_holds_any_load_with_the_motor_off() -> None:
    motor, driver = geared(0.4, 0.0)  # a worm below its friction angle
    drive = StepperDrive(motor, driver)
    drive.set_enabled(False)
    thetas = set()
    for _ in range(50):
        st = drive.advance(DT, -2.0)
        thetas.add(st.theta)
    assert st.stuck and st.omega == 0.0 and len(thetas) == 1, (
        "a self-locking gear (eta_b = 0) cannot be back-driven: no brake needed to hold, no creep")
    drive.set_enabled(True)
    drive.command(-10 * motor.full_step)
    run(drive, 0.1, load=-0.05)
    assert drive.state.theta < -5 * motor.full_step, "the motor can still drive it, also in the load's direction"


def test_gear_backdrive_efficiency_must_not_exceed_the_forward_one() -> None:
    with pytest.raises(ParameterError, match="gear_backdrive_efficiency"):
        StepperParams(gear_efficiency=0.7, gear_backdrive_efficiency=0.8)


# --- back-EMF compensation of the current regulator (issue 13.8) ------------------------------------------------


def test_uncompensated_back_emf_lowers_the_pull_out_torque_by_its_electrical_damping() -> None:
    from prosthesis_sim.models.linear import electrical_damping

    speed = 40.0
    motor, driver = clean_motor()
    drag = electrical_damping(motor, replace(driver, back_emf_compensation=0.0)) * speed
    ideal, chopper = (tf.pull_out_torque(motor, replace(driver, back_emf_compensation=c), speed, high=0.4)
                      for c in (1.0, 0.0))
    assert ideal - chopper == pytest.approx(drag, rel=0.25), (
        f"without back-EMF feed-forward the regulator lets Km*omega/(R + L/tau) of current go: the pull-out torque "
        f"at {speed} rad/s drops by (1 - c) Km^2 omega/(R + L/tau) = {drag:.4f} N*m ({ideal:.4f} -> {chopper:.4f})")


# --- one copy of the shaft torque and of the regulator, checked against their references (issue 12) -----------

ANGLES = st.floats(-0.5, 0.5)
CURRENTS = st.floats(-2.0, 2.0)
SPEEDS = st.floats(-200.0, 200.0)


PRESET = stepper_preset("nema17_17hs4401")
CLEAN = clean_motor()


@settings(deadline=None)
@given(ANGLES, CURRENTS, CURRENTS, st.floats(-1.0, 1.0))
def test_shaft_torque_is_the_electromagnetic_torque_plus_detent_and_load(theta: float, i_a: float, i_b: float,
                                                                        load: float) -> None:
    motor, _ = PRESET
    x = motor.rotor_teeth * theta
    reference = electromagnetic_torque(motor, i_a, i_b, theta) - motor.detent_torque * math.sin(4 * x) + load
    assert shaft_torque(motor.torque_constant, motor.detent_torque, i_a, i_b, math.sin(x), math.cos(x),
                        load) == pytest.approx(reference, abs=1e-12), "the kernels' torque is eq. (1)'s"


@settings(max_examples=300, deadline=None)
@given(CURRENTS, CURRENTS, ANGLES, SPEEDS, CURRENTS, CURRENTS, st.floats(0.0, 1.0), st.floats(-0.3, 0.3),
       st.sampled_from(["averaged", "general"]))
def test_kernel_rates_are_the_reference_ode(i_a: float, i_b: float, theta: float, omega: float, ref_a: float,
                                            ref_b: float, compensation: float, load: float, kernel: str) -> None:
    from prosthesis_sim.models.stepper import _Coefficients, _general_rates, _Shaft, averaged_constants, averaged_rates

    motor, driver = CLEAN
    motor = replace(motor, detent_torque=0.022, mutual_inductance=4e-4)
    driver = replace(driver, back_emf_compensation=compensation)
    shaft = _Shaft(motor, 1e-4, load, 0.0, 0.0, 0.0)  # no friction: the reference ODE slides only
    coef = _Coefficients.of(motor, driver)
    if kernel == "averaged":  # the compiled hot path
        fast = averaged_rates(averaged_constants(coef, shaft), i_a, i_b, theta, omega, ref_a, ref_b)[:3]
    else:
        fast = _general_rates(coef, shaft, None, "loop")(i_a, i_b, theta, omega, ref_a, ref_b)[:3]
    slow = rhs(0.0, [i_a, i_b, theta, omega], motor, driver, ref_a, ref_b, load)
    assert fast == pytest.approx([slow[0], slow[1], slow[3]], rel=1e-9, abs=1e-6), (
        "the integrator's hand-unrolled rates (regulator, clamp, back-EMF compensation, torque) are rhs()")


def test_parameters_replaced_in_place_take_effect_at_the_next_step() -> None:
    """A retune may swap ``drive.motor`` (dynamic state kept): the integrator's cached constants follow it."""
    motor, driver = clean_motor()
    drive = StepperDrive(motor, driver)
    load = 0.5 * motor.torque_constant * driver.current_limit
    run(drive, 0.15, load=-load)  # ringing decays with 2J/D ~ 11 ms
    before = drive.state.load_angle
    drive.motor = replace(motor, torque_constant=0.75 * motor.torque_constant)
    run(drive, 0.15, load=-load)
    assert math.sin(-drive.state.load_angle) == pytest.approx(math.sin(-before) / 0.75, rel=1e-3), (
        "the same load on a weaker magnet sits at a larger load angle: sin(delta) = tau/(Km I)")


DRIVE_DIGEST = """
import hashlib, os, struct
from prosthesis_base.params import replace
from prosthesis_sim.models.stepper import StepperDrive, stepper_preset
if os.environ.get("GENERAL_LOOP"):  # the averaged loop and a held open rotor sub-step by sub-step in Python
    StepperDrive._integrate_averaged = lambda self, n, h, shaft: self._integrate(n, h, shaft, None,
                                                                                 *self._averaged(shaft, None))
    StepperDrive._held_open = lambda self, shaft: False
motor, driver = stepper_preset("nema17_17hs4401")
digest = hashlib.sha256()
for microsteps in (1, 16):
    drive = StepperDrive(motor, replace(driver, microsteps=microsteps))
    drive.command(200 * motor.full_step)
    for k in range(800):
        if k == 600:
            drive.set_enabled(False)  # the bridge opens: the interpreted freewheel kernel
        s = drive.advance(1e-3, -0.05 if k < 400 else 0.02, 0.0 if k < 500 else 0.3)
        digest.update(struct.pack("7d?", s.theta, s.omega, s.i_a, s.i_b, s.v_a, s.torque, s.friction_torque, s.stuck))
    ledger = drive.energy
    digest.update(struct.pack("4d", ledger.electrical_in, ledger.copper, ledger.viscous, ledger.coulomb))
print(digest.hexdigest())
"""


def test_the_compiled_kernel_gives_the_bits_of_the_interpreted_one() -> None:
    """A 200-step move under load, full and 1/16 steps, then the brake and the bridge opened: every state and the
    energy ledger of the numba-compiled averaged loop equal, bit for bit, those of the same loop interpreted and of
    the general sub-step loop the other kernels run (in Python, around the compiled RK4 step); so do those of the
    shortcut for a rotor held with the bridge open (the last 200 steps)."""
    def digest(**env: str) -> str:
        done = subprocess.run([sys.executable, "-c", DRIVE_DIGEST], env={**os.environ, **env}, capture_output=True,
                              text=True, timeout=300, check=True)
        return done.stdout.strip()

    compiled = digest()
    assert compiled == digest(NUMBA_DISABLE_JIT="1"), "interpreted"
    assert compiled == digest(GENERAL_LOOP="1"), "the general loop"
