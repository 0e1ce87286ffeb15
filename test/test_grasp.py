"""Specification of the grasp controller core (prosthesis_control.grasp) against a surrogate plant."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from grasp_surrogate import Surrogate, Trace, run, run_until
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from prosthesis_base.config import node_params, read_params_file
from prosthesis_base.errors import ParameterError
from prosthesis_base.params import from_mapping, specs
from prosthesis_control.force_law import StiffnessEstimator, squeeze_rate
from prosthesis_control.grasp import GraspController, GraspParams
from prosthesis_control.interface import FaultKind, GraspInputs, GraspState
from prosthesis_control.stall import StallMonitor

S = GraspState
CONFIG = Path(__file__).resolve().parent.parent / "config" / "grasp.yaml"


def grasp(
    target: float = 20.0, stiffness: float = 20.0, **plant: float
) -> tuple[GraspController, Surrogate, Trace]:
    """Power up, command ``target`` and run until HOLDING (or 1.5 s)."""
    controller = GraspController()
    surrogate = Surrogate(stiffness=stiffness, **plant)  # type: ignore[arg-type]
    trace = run(controller, surrogate, 0.05)
    controller.set_target(target)
    run_until(controller, surrogate, S.HOLDING, 1.5, trace)
    return controller, surrogate, trace


def inputs(time: float, force: float = 0.0, stamp: float | None = None, **kw: float | str) -> GraspInputs:
    values: dict[str, object] = {
        "time": time,
        "force": force,
        "force_stamp": time if stamp is None else stamp,
        "force_saturated": False,
        "motor_angle": 0.0,
        "motor_velocity": 0.0,
        "brake_torque": 0.0,
        "lost_steps": 0,
    }
    values.update(kw)
    return GraspInputs(**values)  # type: ignore[arg-type]


# ---------------------------------------------------------------- parameters


def test_defaults_match_the_contract_names_and_ranges() -> None:
    p = GraspParams()
    assert p.max_grip_force >= 60.0, "the grip limit must admit the required 60 N maximum grip"
    assert 1.0 <= p.contact_threshold <= 1.5, "contact threshold near Romano et al.'s 1.2 N, above sensor range_min"
    assert 10.0 <= p.close_speed / (2 * math.pi) <= 12.0, (
        "closing at 11 motor rev/s (80:1 gear, 6 mm pulley, 12 V: the design front, docs/design.md)")
    assert p.brake_engage_wait >= 0.025, "the brake needs its 15-30 ms engage time before the motor may let go"
    assert p.sensor_timeout == 0.05


def test_yaml_defaults_equal_dataclass_defaults() -> None:
    section = node_params(read_params_file(CONFIG), "grasp_controller")
    assert set(section) == set(specs(GraspParams)), "config/grasp.yaml lists every controller parameter"
    assert from_mapping(GraspParams, section) == GraspParams(), "config/grasp.yaml repeats the dataclass defaults"


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"max_grip_force": -1.0}, "max_grip_force"),
        ({"contact_threshold": 70.0}, "max_grip_force"),
        ({"max_motor_angle": -1.0}, "max_motor_angle"),
        ({"brake_engage_timeout": 0.01}, "brake_engage_timeout"),
        ({"contact_confirm_samples": 1.5}, "contact_confirm_samples"),
        ({"sensor_timeout": math.nan}, "sensor_timeout"),
    ],
)
def test_impossible_parameters_are_refused_with_their_name(changes: dict[str, float], name: str) -> None:
    with pytest.raises(ParameterError) as err:
        GraspParams(**changes)  # type: ignore[arg-type]
    assert err.value.name == name, f"the message must name {name}: {err.value}"


# ---------------------------------------------------------------- helpers


def test_squeeze_rate_is_normalised_by_stiffness_and_clipped() -> None:
    assert squeeze_rate(10.0, 20.0, 30.0, 100.0) == pytest.approx(15.0), "dθ/dt = g·e/k̂"
    assert squeeze_rate(10.0, 1.0, 30.0, 25.0) == 25.0, "rate clipped at the squeeze speed limit"
    assert squeeze_rate(-10.0, 1.0, 30.0, 25.0) == -25.0


def test_stiffness_estimate_converges_from_the_stiff_prior() -> None:
    est = StiffnessEstimator(0.003, 2.0, 100.0, 0.25)
    est.reset(0.0)
    est.anchor(1.2)
    assert est.update(1.2) == 100.0, "without travel the estimate stays at the stiff (safe) prior"
    for _ in range(200):
        est.track(1.0, 0.001)
    assert est.update(1.2 + 10.0) == pytest.approx(10.25, rel=0.01), "secant (ΔF + margin)/Δθ for k = 10 N/rad"


def test_stall_monitor_needs_progress_over_the_window() -> None:
    mon = StallMonitor(0.1, 0.05)
    assert not any(mon.update(0.001 * i, 0.03 * i, 0.03 * i + 0.5, True) for i in range(300)), (
        "a rotor moving 30 rad/s makes progress: no stall"
    )
    mon.reset()
    fired = [mon.update(0.001 * i, 1.0, 1.5, True) for i in range(200)]
    assert fired.index(True) == 100, "a rotor stuck 0.5 rad behind its command stalls after exactly the window"


# ---------------------------------------------------------------- grasp cycle


def test_full_cycle_open_closing_squeezing_holding_releasing_open() -> None:
    controller, plant, trace = grasp(20.0)
    controller.set_target(0.0)
    run_until(controller, plant, S.OPEN, 1.0, trace)
    assert trace.states_visited() == [S.OPEN, S.CLOSING, S.SQUEEZING, S.HOLDING, S.RELEASING, S.OPEN], (
        "the Romano close-load-hold-unload-open sequence"
    )
    assert abs(plant.angle) <= controller.params.position_tolerance, "finger back at the open motor angle"
    assert plant.fights == 0, "the motor was never commanded to move against an engaged brake"


@pytest.mark.parametrize("stiffness", [5.0, 10.0, 20.0, 50.0, 100.0])
@pytest.mark.parametrize(("lag", "sample_period"), [(0.002, 0.001), (0.005, 0.001), (0.005, 0.002)])
def test_reaches_20N_within_0p3s_of_contact_without_overshoot(
    stiffness: float, lag: float, sample_period: float
) -> None:
    target = 20.0
    _, plant, trace = grasp(
        target, stiffness, sensor_lag=lag, sample_period=sample_period, noise_std=0.05, seed=3
    )
    contact = trace.first(S.SQUEEZING)
    reached = next(
        i for i in range(contact, len(trace.time)) if all(abs(f - target) <= 0.5 for f in trace.true_force[i:])
    )
    assert trace.time[reached] - trace.time[contact] <= 0.3, (
        f"k = {stiffness} N/rad: the force must be within 0.5 N of 20 N within 0.3 s of contact"
    )
    assert max(trace.true_force) <= 1.05 * target, (
        f"k = {stiffness} N/rad: overshoot {max(trace.true_force) - target:.2f} N above 5 % of the target"
    )
    assert trace.current() is S.HOLDING, "a settled squeeze ends on the brake"
    assert abs(plant.true_force - target) <= 0.5, "steady grip error within 0.5 N while holding"


def test_holding_has_motor_off_and_brake_on() -> None:
    controller, plant, trace = grasp(20.0)
    trace = run(controller, plant, 0.5, trace)
    held = [c for c in trace.commands if c.state is S.HOLDING]
    assert held, "the grasp reached HOLDING"
    assert all(not c.motor_enabled and c.brake_engaged for c in held), (
        "holding on the power-off brake lets the motor cool: coils off, brake on"
    )
    assert plant.drops == 0 and abs(plant.true_force - 20.0) <= 0.5, "the brake alone keeps the grip"
    first = trace.first(S.HOLDING)
    engage = max(i for i in range(first) if not trace.brake_engaged[i]) + 1
    assert trace.time[first] - trace.time[engage] >= controller.params.brake_engage_wait - 1e-9, (
        "the motor may only let go after the brake had its engage time"
    )
    assert trace.brake_torque[first] >= controller.params.brake_holding_torque, (
        "the motor let go only after the brake reported holding torque"
    )


def test_release_energises_motor_before_releasing_the_brake() -> None:
    controller, plant, trace = grasp(20.0)
    start = len(trace.time)
    controller.set_target(0.0)
    run_until(controller, plant, S.OPEN, 1.0, trace)
    on = next(i for i in range(start, len(trace.time)) if trace.motor_enabled[i])
    off = next(i for i in range(start, len(trace.time)) if not trace.brake_engaged[i])
    assert trace.time[off] - trace.time[on] >= controller.params.brake_release_lead - 1e-9, (
        "the motor must be energised and holding before the brake lets go (overlap, no drop)"
    )
    moving = next(i for i in range(start, len(trace.time)) if trace.angle[i] < trace.angle[start] - 1e-6)
    assert trace.brake_torque[moving - 1] <= controller.params.brake_free_torque, (
        "the finger starts opening only once the brake reports it is released"
    )
    for i in range(len(trace.time)):
        assert trace.motor_enabled[i] or trace.brake_engaged[i], "never motor off and brake released together"
    assert plant.drops == 0 and plant.fights == 0


def test_slip_while_holding_regrips_to_target_plus_margin() -> None:
    controller, plant, trace = grasp(20.0)
    plant.contact_angle += 4.0 / plant.stiffness  # the object slides away: normal force drops by 4 N
    run(controller, plant, 1.0, trace)
    regrip = 20.0 * (1.0 + controller.params.slip_margin)
    diag = trace.commands[-1].diagnostics
    assert diag.slips == 1 and diag.regrips == 1, "one force drop is one slip and one re-grip"
    assert trace.current() is S.HOLDING, "after the re-grip the finger holds on the brake again"
    assert abs(plant.true_force - regrip) <= 0.5, f"re-grip squeezes to target·(1 + margin) = {regrip} N"
    assert plant.fights == 0 and plant.drops == 0, "re-grip sequencing: motor on, then brake off, then squeeze"


def test_creep_below_the_hold_band_resqueezes_with_the_motor_on_only_meanwhile() -> None:
    """A relaxing object: the force held on the brake sinks 0.5 N/s. Below ``target (1 - hold_band)`` for
    ``hold_band_time`` the controller re-squeezes to the target (not a slip, no margin), through the unlock
    sequence, and brakes again with the motor off."""
    controller, plant, trace = grasp(20.0)
    start = len(trace.time)
    for _ in range(400):  # 4 s in 10 ms slices
        plant.contact_angle += 0.5 * 0.01 / plant.stiffness
        run(controller, plant, 0.01, trace)
    diag = trace.commands[-1].diagnostics
    assert diag.resqueezes >= 2 and diag.slips == 0, f"creep re-squeezes, it is not a slip: {diag}"
    band = 20.0 * (1.0 - controller.params.hold_band)
    assert min(trace.true_force[start:]) >= band - 0.5 * 0.1 - 0.2, "the grip never sinks far below the band"
    for i in range(start, len(trace.time)):
        if trace.motor_enabled[i]:
            assert trace.state[i] is S.SQUEEZING, "the motor is on only while it re-squeezes"
    assert plant.fights == 0 and plant.drops == 0, "unlock sequence: motor on, then brake off; lock: brake, then off"
    assert trace.current() is S.HOLDING or trace.state[-1] is S.SQUEEZING


def test_hold_band_must_be_inside_the_slip_threshold() -> None:
    with pytest.raises(ParameterError) as err:
        GraspParams(hold_band=0.2)
    assert err.value.name == "hold_band"


def test_new_target_while_holding_resqueezes() -> None:
    controller, plant, trace = grasp(20.0)
    controller.set_target(35.0)
    run(controller, plant, 1.0, trace)
    assert trace.states_visited()[-2:] == [S.SQUEEZING, S.HOLDING]
    assert abs(plant.true_force - 35.0) <= 0.5, "a new target is squeezed to and held"


@pytest.mark.parametrize("state", [S.CLOSING, S.SQUEEZING, S.HOLDING])
def test_stale_sensor_faults_within_timeout_and_holds_on_the_brake(state: GraspState) -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0)
    trace = run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, state, 1.5, trace)
    assert trace.current() is state
    plant.freeze_sensor()
    frozen = plant.stamp
    trace = run_until(controller, plant, S.FAULT, 0.5, trace)
    fault = trace.commands[-1]
    assert fault.state is S.FAULT, f"stale force data in {state.value} must fault"
    age = trace.time[-1] - frozen
    assert controller.params.sensor_timeout - plant.dt < age <= controller.params.sensor_timeout + 1e-9, (
        f"the fault comes when the last sample is sensor_timeout old, not {age * 1e3:.1f} ms")
    holding = controller.params.brake_holding_torque
    assert fault.brake_engaged is (state is S.HOLDING), (
        "a turning rotor (closing, squeezing) is stopped by the motor before the brake clamps; a held one is clamped")
    assert fault.motor_enabled is (trace.brake_torque[-1] < holding or state is not S.HOLDING), (
        "the coils hold the angle until the brake holds; from HOLDING they stay off")
    assert "force data" in fault.reason and "sensor_timeout" in fault.reason, fault.reason
    assert fault.diagnostics.stale_faults == 1
    assert fault.fault is not None and fault.fault.kind is FaultKind.STALE_FORCE and not fault.fault.latched
    assert fault.fault.cause_present is True and fault.fault.since == trace.time[-1]
    assert "clears by itself" in fault.fault.clear
    run(controller, plant, 0.01, trace)
    assert trace.commands[-1].brake_engaged, "the stopped rotor is clamped at once, long before fault_stop_timeout"
    run(controller, plant, 0.1, trace)
    assert trace.current() is S.FAULT and not trace.motor_enabled[-1], "coils off once the brake holds"
    assert trace.brake_torque[-1] >= holding


def test_stall_while_closing_faults() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0, contact_angle=50.0, blocked_angle=2.0)  # jammed, sensor sees nothing
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, S.FAULT, 1.0)
    assert trace.current() is S.FAULT, "a finger that cannot move while commanded is a stall, not a hang"
    assert "stall" in trace.commands[-1].reason
    assert trace.commands[-1].diagnostics.stalls == 1
    blocked = next(i for i, a in enumerate(trace.angle) if a >= 2.0)
    assert trace.time[-1] - trace.time[blocked] <= controller.params.stall_window + 0.01, (
        "stall detected one window after the last progress"
    )
    assert trace.commands[-1].brake_engaged


def test_no_contact_before_max_travel_faults() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0, contact_angle=controller.params.max_motor_angle + 10.0)  # nothing to grasp
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, S.FAULT, 2.0)
    assert trace.current() is S.FAULT and "max travel" in trace.commands[-1].reason
    assert max(trace.angle) <= controller.params.max_motor_angle + 1e-9, "never driven beyond the end of travel"


def test_lost_steps_while_squeezing_fault() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=5.0)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, S.SQUEEZING, 1.0)
    run(controller, plant, 0.02, trace)
    plant.lost_steps += 1
    run(controller, plant, 0.002, trace)
    assert trace.current() is S.FAULT, "a driver that lost steps has an unknown rotor angle: stop squeezing"
    assert trace.commands[-1].diagnostics.lost_step_faults == 1
    angle = plant.angle
    run(controller, plant, 0.1, trace)
    assert plant.angle == pytest.approx(angle, abs=1e-9), "no blind squeezing in FAULT: the target stays put"


def test_target_is_clamped_and_nan_rejected() -> None:
    controller = GraspController()
    assert controller.set_target(math.nan) is False, "NaN is not a force"
    assert controller.set_target(math.inf) is False, "inf is not a force"
    cmd = controller.step(inputs(0.0))
    assert cmd.state is S.OPEN, "a rejected command changes nothing"
    assert cmd.diagnostics.rejected_targets == 2
    assert controller.set_target(500.0) is True
    cmd = controller.step(inputs(0.001, brake_torque=2.0))
    assert cmd.state is S.CLOSING
    assert cmd.diagnostics.clamped_targets == 1, "500 N clamped to max_grip_force, counted"
    assert cmd.force_target <= controller.params.max_grip_force, "never regulated above max_grip_force"
    assert controller.set_target(0.3) is True
    cmd = controller.step(inputs(0.002, brake_torque=2.0))
    assert cmd.force_target == controller.params.contact_threshold, (
        "a grip below the contact threshold cannot be sensed, so it is raised to the threshold"
    )
    assert cmd.diagnostics.clamped_targets == 2


def test_overforce_backs_off_immediately() -> None:
    controller = GraspController(GraspParams(max_grip_force=60.0))
    plant = Surrogate(stiffness=20.0)
    run(controller, plant, 0.05)
    controller.set_target(50.0)
    trace = run_until(controller, plant, S.SQUEEZING, 1.0)
    while plant.true_force < 45.0:
        run(controller, plant, plant.dt, trace)
    assert trace.current() is S.SQUEEZING
    plant.contact_angle -= 1.0  # the object is pushed into the finger: +20 N, beyond 60 N
    before = plant.angle
    run(controller, plant, 0.02, trace)
    assert plant.angle < before - 0.3, "force above max_grip_force: the motor backs off at once, at full speed"
    run(controller, plant, 0.5, trace)
    assert trace.commands[-1].diagnostics.overforce_events == 1
    assert trace.current() is S.HOLDING, "the over-force cleared in time: no FAULT"
    assert abs(plant.true_force - 50.0) <= 0.5, "and the grip regulates back to the target"


def test_overforce_that_does_not_clear_faults() -> None:
    controller, plant, trace = grasp(20.0)
    plant.contact_angle = -5.0  # an external load crushes the object into the finger: 100 N even when open
    start = len(trace.time)
    run_until(controller, plant, S.FAULT, 1.0, trace)
    fault = trace.commands[-1]
    assert fault.state is S.FAULT and "max_grip_force" in fault.reason, (
        "a force above max_grip_force that backing off cannot clear is a fault"
    )
    over = next(i for i in range(start, len(trace.time)) if trace.measured[i] > controller.params.max_grip_force)
    assert trace.time[-1] - trace.time[over] <= controller.params.overforce_timeout + 0.002
    run(controller, plant, controller.params.fault_stop_timeout, trace)
    assert trace.commands[-1].brake_engaged, "in FAULT the brake is engaged once the motor has stopped the rotor"
    assert fault.diagnostics.saturated_samples > 0, "the 150 N sensor range end was reported and counted"


def test_a_stale_force_fault_clears_by_itself_and_the_grasp_resumes() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, S.HOLDING, 1.5)
    plant.freeze_sensor()
    run_until(controller, plant, S.FAULT, 0.5, trace)
    run(controller, plant, 0.2, trace)
    assert trace.current() is S.FAULT and trace.commands[-1].fault.cause_present is True  # type: ignore[union-attr]
    plant.unfreeze_sensor()
    run_until(controller, plant, S.HOLDING, 1.5, trace)
    assert trace.states_visited()[-3:] == [S.FAULT, S.SQUEEZING, S.HOLDING], "fresh data: resume to the target"
    assert abs(plant.true_force - 20.0) <= 0.5
    assert plant.drops == 0 and plant.fights == 0


def test_a_latched_fault_stays_until_a_new_command_then_recovers() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, S.SQUEEZING, 1.5)
    plant.lost_steps += 1
    run(controller, plant, 0.5, trace)
    fault = trace.commands[-1].fault
    assert trace.current() is S.FAULT and fault is not None and fault.kind is FaultKind.LOST_STEPS
    assert fault.latched and fault.cause_present is None and "grasp/command 0" in fault.clear, fault
    controller.set_target(25.0)
    run_until(controller, plant, S.HOLDING, 1.5, trace)
    assert trace.states_visited()[-3:] == [S.FAULT, S.SQUEEZING, S.HOLDING], "in contact: recover by squeezing"
    assert abs(plant.true_force - 25.0) <= 0.5
    plant.freeze_sensor()
    run_until(controller, plant, S.FAULT, 0.5, trace)
    controller.set_target(0.0)
    run_until(controller, plant, S.OPEN, 1.0, trace)
    assert trace.states_visited()[-3:] == [S.FAULT, S.RELEASING, S.OPEN], "target 0 releases from FAULT"
    assert plant.drops == 0 and plant.fights == 0


def test_positive_target_in_fault_waits_for_fresh_data() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    run_until(controller, plant, S.HOLDING, 1.5)
    plant.freeze_sensor()
    trace = run_until(controller, plant, S.FAULT, 0.5)
    controller.set_target(20.0)
    run(controller, plant, 0.1, trace)
    assert trace.current() is S.FAULT, "no squeezing on stale force data"
    assert "20 N waits for fresh force data" in trace.commands[-1].waiting, trace.commands[-1].waiting
    plant.unfreeze_sensor()
    run_until(controller, plant, S.HOLDING, 1.0, trace)
    assert trace.current() is S.HOLDING, "the pending target applies once force data is fresh"


def test_a_grasp_commanded_without_force_data_waits_open_then_closes() -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=20.0)
    run(controller, plant, 0.05)
    plant.freeze_sensor()
    trace = run(controller, plant, 0.2)
    controller.set_target(20.0)
    run(controller, plant, 0.3, trace)
    assert trace.states_visited()[-1:] == [S.OPEN], "no closing on stale force data, and no FAULT either"
    waiting = trace.commands[-1].waiting
    assert "20 N waits for fresh force data (force data 500.0 ms old" in waiting, waiting
    plant.unfreeze_sensor()
    run_until(controller, plant, S.HOLDING, 1.5, trace)
    assert trace.states_visited()[-4:] == [S.OPEN, S.CLOSING, S.SQUEEZING, S.HOLDING]
    assert trace.commands[-1].waiting == "" and trace.commands[-1].diagnostics.faults == 0


def test_a_grasp_commanded_before_every_input_arrived_waits_for_them() -> None:
    """A realtime controller commanded before its first motor state: the placeholders (angle 0, brake released)
    must not drive a grasp (it stalled at 0.000 rad and FAULTed); it waits, saying for what, then closes."""
    controller = GraspController()
    t = 0.0
    for k in range(100):
        t = k * 1e-3
        if k == 10:
            assert controller.set_target(20.0)
        cmd = controller.step(inputs(t, missing="motor/joint_states, motor/driver"))
    assert cmd.state is S.OPEN and cmd.fault is None and cmd.diagnostics.faults == 0
    assert cmd.waiting == "target 20 N waits for motor/joint_states, motor/driver (never received)", cmd.waiting
    cmd = controller.step(inputs(t + 1e-3))
    assert cmd.state is S.CLOSING and cmd.waiting == ""


def test_fault_switches_the_coils_off_once_the_brake_holds_unless_it_is_the_brakes() -> None:
    """End of travel (an object too soft for the target): brake on, coils off once it holds. A brake that loses
    its torque while HOLDING: the coils stay on, holding the angle."""
    controller = GraspController()
    plant = Surrogate(stiffness=0.2)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    trace = run_until(controller, plant, S.FAULT, 3.0)
    assert trace.commands[-1].fault.kind is FaultKind.END_OF_TRAVEL  # type: ignore[union-attr]
    assert trace.motor_enabled[-1], "the brake does not hold yet: the coils hold the angle"
    run(controller, plant, 0.2, trace)
    engaged = next(i for i in range(len(trace.state)) if trace.state[i] is S.FAULT)
    off = next(i for i in range(engaged, len(trace.state)) if not trace.motor_enabled[i])
    wait = controller.params.brake_engage_wait
    assert trace.time[off] - trace.time[engaged] >= wait - 1e-9 and trace.brake_torque[off] >= (
        controller.params.brake_holding_torque), "coils off only after brake_engage_wait with holding torque"
    assert not any(trace.motor_enabled[off:]) and not trace.commands[-1].fault.motor_on  # type: ignore[union-attr]

    controller, plant, trace = grasp(20.0)
    plant.brake_nominal = 0.5  # the brake weakens below brake_holding_torque
    run_until(controller, plant, S.FAULT, 0.5, trace)
    run(controller, plant, 0.2, trace)
    fault = trace.commands[-1].fault
    assert fault is not None and fault.kind is FaultKind.BRAKE_HOLD and fault.cause_present is True
    assert all(trace.motor_enabled[trace.first(S.FAULT):]), "a brake fault keeps the motor holding the angle"


def test_deterministic_bit_identical_runs() -> None:
    a = grasp(20.0, 30.0, noise_std=0.05, seed=7)[2]
    b = grasp(20.0, 30.0, noise_std=0.05, seed=7)[2]
    assert a.commands == b.commands, "same inputs must give the same commands (lockstep replay)"


# ---------------------------------------------------------------- property


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    stiffness=st.floats(5.0, 100.0),
    lag=st.floats(0.002, 0.005),
    sample_period=st.sampled_from([0.001, 0.002]),
    schedule=st.lists(
        st.tuples(
            st.floats(0.0, 0.6),
            st.one_of(st.floats(-10.0, 200.0), st.just(0.0), st.just(math.nan), st.just(60.0)),
        ),
        min_size=1,
        max_size=6,
    ),
)
def test_never_exceeds_max_force_and_never_unsupported_in_contact(
    stiffness: float, lag: float, sample_period: float, schedule: list[tuple[float, float]]
) -> None:
    controller = GraspController()
    plant = Surrogate(stiffness=stiffness, sensor_lag=lag, sample_period=sample_period, noise_std=0.05, seed=1)
    trace = run(controller, plant, 0.03)
    for delay, target in schedule:
        controller.set_target(target)
        run(controller, plant, delay + 0.001, trace)
    run(controller, plant, 0.6, trace)
    limit = controller.params.max_grip_force
    assert max(trace.true_force) <= limit, f"grip force {max(trace.true_force):.2f} N beyond max_grip_force"
    for i, cmd in enumerate(trace.commands):
        if trace.true_force[i] > 0.0:
            assert cmd.motor_enabled or cmd.brake_engaged, (
                f"t = {trace.time[i]:.3f} s: motor off and brake released while gripping would drop the object"
            )
            assert cmd.motor_enabled or trace.brake_torque[i] >= controller.params.brake_holding_torque, (
                f"t = {trace.time[i]:.3f} s: motor off before the brake reports holding torque"
            )
    assert plant.drops == 0, "the rotor was never left unsupported under load"
    assert plant.fights == 0, "the motor was never driven against an engaged brake"



def test_the_brake_engage_timeout_is_judged_in_the_brakes_own_reports() -> None:
    """A brake report that comes late is not a brake that does not clamp (a brake node starved of CPU):
    ``brake_engage_timeout`` counts in the reports' stamps. The reports stay at the one made when the brake was
    commanded (0 N·m) for 3 timeouts, then say 0 N·m on time: the FAULT comes at the first on-time report."""
    controller = GraspController()
    plant = Surrogate(stiffness=20.0)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    timeout = controller.params.brake_engage_timeout
    engaged_at: float | None = None
    fault_at: float | None = None
    for _ in range(3000):
        seen = plant.inputs()
        if engaged_at is not None:
            late = seen.time < engaged_at + 3 * timeout
            seen = dataclasses.replace(seen, brake_torque=0.0, brake_stamp=engaged_at if late else seen.time)
        cmd = controller.step(seen)
        if engaged_at is None and cmd.brake_engaged and cmd.state is S.SQUEEZING:
            engaged_at = seen.time
        if cmd.state is S.FAULT:
            fault_at = seen.time
            assert "after engage" in cmd.reason, cmd.reason
            break
        plant.advance(cmd)
    assert engaged_at is not None and fault_at is not None, "the grasp settled, engaged the brake and FAULTed"
    assert fault_at == pytest.approx(engaged_at + 3 * timeout, abs=plant.dt + 1e-9), (
        "no FAULT while the reports were late; at the first report stamped the timeout after the engage")


def test_the_brake_counts_as_free_only_on_a_report_made_after_the_release() -> None:
    """A brake that reports late (a realtime brake node starved of CPU) while a stale-force FAULT clamps it and
    clears: its last report, made before the clamp, says 0 N·m. The motion resumes only on a report stamped after
    the release (before, it resumed at once against the clamped brake: the driver lost steps and the FAULT
    latched, as in the realtime respawn re-grasp of test_faults.py)."""
    controller = GraspController()
    plant = Surrogate(stiffness=20.0, contact_angle=10.0)
    run(controller, plant, 0.05)
    controller.set_target(20.0)
    run(controller, plant, 0.1)
    assert plant.brake_torque == 0.0 and controller.state is S.CLOSING
    stalled = plant.time
    late_until = stalled + 0.3  # the brake's reports stay at the last one made before the stall
    plant.freeze_sensor()
    states, released_at, moved_at = [], None, None
    for _ in range(1500):
        seen = plant.inputs()
        if seen.time < late_until:
            seen = dataclasses.replace(seen, brake_torque=0.0, brake_stamp=stalled - plant.dt)
        if seen.time >= stalled + 0.2:
            plant.unfreeze_sensor()
        held = plant.angle
        cmd = controller.step(seen)
        states.append(cmd.state)
        if released_at is None and states.count(S.FAULT) and not cmd.brake_engaged:
            released_at = seen.time
        plant.advance(cmd)
        if released_at is not None and moved_at is None and plant.angle > held + 1e-9:
            moved_at = seen.time
        if cmd.state is S.HOLDING:
            break
    assert S.FAULT in states and released_at is not None and moved_at is not None, states[-1:]
    assert moved_at >= late_until, f"moved at {moved_at:.3f} s on a report from before the release"
    assert plant.fights == 0 and plant.lost_steps == 0
    assert states[-1] is S.HOLDING, states[-1]


@pytest.mark.parametrize("start", ["power-up on a held finger", "release of a hold"])
def test_a_brake_that_does_not_free_is_waited_for_before_opening(start: str) -> None:
    """A brake that has not heard the release (a controller respawned on a held finger, its brake/command not
    matched yet) still holds 0.5 s after it: the rotor is held where it is, one ``brake_timeouts`` is counted and
    the reason says so, and the finger opens once the brake frees. (It opened anyway after
    ``brake_release_timeout``: against the brake the motor lost steps, and the next grasp squeezed blind.)"""
    controller = GraspController()
    if start == "power-up on a held finger":
        plant = Surrogate(stiffness=20.0, angle=4.0)
    else:
        controller, plant, _ = grasp(20.0)
        assert controller.state is S.HOLDING
        controller.set_target(0.0)
    held, deaf_until = plant.angle, plant.time + 0.5
    trace = Trace()
    while plant.time < deaf_until:
        cmd = controller.step(plant.inputs())
        trace.state.append(cmd.state)
        plant.advance(dataclasses.replace(cmd, brake_engaged=True))  # the brake does not hear the release
        assert plant.angle == held and plant.fights == 0, f"moved against the brake at {plant.time:.3f} s"
    assert controller.diagnostics.brake_timeouts == 1
    assert "waiting for it to free before opening" in cmd.reason, cmd.reason
    run_until(controller, plant, S.OPEN, 2.0, trace)
    run(controller, plant, 0.5, trace)
    assert controller.state is S.OPEN and abs(plant.angle - controller.params.open_angle) < 1e-6
    assert plant.fights == 0 and plant.drops == 0


def test_a_grasp_after_lost_steps_allows_for_the_drivers_offset() -> None:
    """The driver lost steps while the finger was opening against a clamped brake (its watchdog engaged it for a
    starved controller): its step count is 0.5 rad of rotor behind the rotor. A new grasp sent in contact must
    squeeze from where the rotor is. (It commanded rotor angles as if the count were right: the driver moved the
    rotor 0.5 rad further, 10 N more on this object at once, and in a realtime run the re-grasp of 25 N reached
    75.8 N, an overforce FAULT.)"""
    controller, plant, trace = grasp(20.0)
    assert controller.state is S.HOLDING
    plant.step_offset, plant.lost_steps = -0.5, 16
    controller.set_target(25.0)
    start = len(trace.time)
    run_until(controller, plant, S.HOLDING, 1.5, trace)
    run(controller, plant, 0.2, trace)
    assert controller.state is S.HOLDING, trace.states_visited()[-3:]
    assert max(trace.true_force[start:]) <= 25.0 + controller.params.force_tolerance
    assert abs(plant.true_force - 25.0) <= controller.params.force_tolerance
    assert plant.fights == 0 and plant.drops == 0


@pytest.mark.parametrize("report_first", [0.0, 0.005], ids=["together", "steps reported 5 ms first"])
def test_a_rotor_that_stalls_on_the_object_before_the_contact_is_seen_squeezes_on(report_first: float) -> None:
    """The force samples stop for 40 ms (less than sensor_timeout) just before contact, as a realtime sensor's
    can: the finger runs onto the object at close_speed and the rotor stalls there, 8 steps lost. The first
    fresh sample shows the contact: the grasp squeezes on from where the rotor stands, the offset allowed for, and
    holds the target. (It latched a lost-steps FAULT: the realtime respawn re-grasp's "lost 8 steps while
    CLOSING" at 31.2 N, in a CI run.) Steps lost without contact force stay a FAULT: test_lost_steps_while_*."""
    controller = GraspController()
    plant = Surrogate(stiffness=20.0, contact_angle=4.0)
    run(controller, plant, 0.05)
    controller.set_target(25.0)
    trace = Trace()
    while plant.angle < plant.contact_angle - 0.5:
        run(controller, plant, plant.dt, trace)
    plant.freeze_sensor()
    run(controller, plant, 0.04, trace)
    assert controller.state is S.CLOSING and plant.true_force > 25.0, "ran onto the object unseen"
    plant.step_offset, plant.lost_steps = 0.1, 8  # the stall: the driver's count went on, the rotor did not
    run(controller, plant, report_first, trace)  # the driver's report can come before the force sample
    plant.unfreeze_sensor()
    run_until(controller, plant, S.HOLDING, 2.0, trace)
    assert S.FAULT not in trace.states_visited(), trace.commands[-1].reason
    assert "the rotor stalled on the object (8 steps lost, allowed for)" in next(
        c.reason for c in trace.commands if c.state is S.SQUEEZING)
    run(controller, plant, 0.2, trace)
    assert controller.state is S.HOLDING and abs(plant.true_force - 25.0) <= controller.params.force_tolerance
