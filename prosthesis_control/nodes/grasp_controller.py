"""``grasp_controller`` node: closes the loop (core: the controller its ``controller`` parameter names,
:mod:`prosthesis_control.controller`; ``grasp`` by default). It declares that controller's own parameters and
translates topics to :class:`~prosthesis_control.interface.GraspInputs` and the commands back; it never names a
controller's fields.

Subscribes ``grasp/command`` (Float64 target grip force [N]; 0 = release and open; also the ``gripper_cmd`` action
where control_msgs is installed, :mod:`prosthesis_control.nodes.gripper_action`), ``fingertip/wrench``
(measured force), ``motor/joint_states``, ``motor/driver`` (lost steps) and ``brake/state``. Publishes every step
``motor/command`` (target angle, speed limit), ``motor/enable``, ``brake/command`` and ``grasp/state``, plus
``grasp/target`` (Float64: the force set-point in force after clamping to ``[0, max_grip_force]``).

The measured force alone does not say whether the sensor clipped it: the node knows the sensor's full scale
(``range_max``, shared with ``force_sensor`` through the params-file's ``/**`` section) and tells the controller
a reading at it is saturated.
"""

from __future__ import annotations

import math
from typing import Any

from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, String

from prosthesis_base.layouts import COMMANDED, LOST_STEPS, MOTOR_COMMAND, MOTOR_DRIVER
from prosthesis_base.params import specs
from prosthesis_base.ros import diagnostics as diag
from prosthesis_base.ros.intra import listened
from prosthesis_base.ros.lockstep.events import EventPublisher
from prosthesis_base.ros.lockstep.inputs import CommandInput, StampedInput
from prosthesis_base.ros.lockstep.qos import STATE_QOS
from prosthesis_base.ros.lockstep.stamps import stamp_to_ns
from prosthesis_base.ros.parameters import declare
from prosthesis_base.ros.runtime import run_node
from prosthesis_base.ros.shell import (
    MOTOR_FRAME,
    ShellNode,
    check_joint_state,
    check_motor_state,
    check_wrench,
    fill_joint_state,
    joint_state,
)
from prosthesis_base.units import NS_PER_S
from prosthesis_control.controller import ControllerChoice, SensorFullScale, make_controller, saturated
from prosthesis_control.interface import GraspCommand, GraspInputs, initial_grasp_inputs
from prosthesis_control.nodes import gripper_action

BOOLS = (Bool(data=False), Bool(data=True))
"""The commands offered to an :class:`EventPublisher`, never changed: it keeps them to compare with the next."""


def check_target(msg: Float64) -> str | None:
    """Rejection reason for a ``grasp/command`` that is not a finite force, else None."""
    value = float(msg.data)
    return None if value == value and abs(value) != float("inf") else "non-finite grip force target"


def status_message(cmd: GraspCommand) -> str:
    """The ``/diagnostics`` message: the state and its reason; for FAULT since when, whether its cause is still
    there and how it clears; a target that waits, and what for."""
    text = f"{cmd.state.value}: {cmd.reason}"
    fault = cmd.fault
    if fault is not None:
        cause = {True: "cause present", False: "cause gone", None: "cause not observable in FAULT"}
        text += f" (since t = {fault.since:.3f} s; {cause[fault.cause_present]}; {fault.clear})"
    if cmd.waiting:
        text += f"; {cmd.waiting}"
    return text


def fault_values(cmd: GraspCommand) -> dict[str, object]:
    """The fault's key-values (empty strings when not in FAULT, so every report has the same keys)."""
    fault = cmd.fault
    if fault is None:
        return {"fault": "", "fault_since": "", "fault_cause_present": "", "fault_latched": "", "fault_clear": "",
                "waiting": cmd.waiting}
    present = "unknown" if fault.cause_present is None else fault.cause_present
    return {"fault": fault.kind.value, "fault_since": round(fault.since, 6), "fault_cause_present": present,
            "fault_latched": fault.latched, "fault_clear": fault.clear, "waiting": cmd.waiting}


class GraspControllerNode(ShellNode):
    """Translates the finger's topics to :class:`GraspInputs` and the controller's commands back to topics."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("grasp_controller", **node_options)
        self.choice = declare(self, ControllerChoice, read_only=specs(ControllerChoice))
        kind = self.choice.kind
        self.params = declare(self, kind.params)
        self.full_scale = declare(self, SensorFullScale)
        self.controller = make_controller(self.choice, self.params)
        self.live.track(kind.params, self.params, self.changes.deferred(self._retune))
        self.live.track(SensorFullScale, self.full_scale, self.changes.deferred(self._on_full_scale))
        self.force = StampedInput(self, WrenchStamped, "fingertip/wrench", validate=check_wrench,
                                   qos=self.input_qos)
        self.motor = StampedInput(self, JointState, "motor/joint_states", validate=check_motor_state,
                                   qos=self.input_qos)
        self.driver = StampedInput(self, JointState, "motor/driver",
                                    validate=lambda m: check_joint_state(m, MOTOR_DRIVER.names), qos=self.input_qos)
        self.brake = StampedInput(self, WrenchStamped, "brake/state", validate=check_wrench, qos=self.input_qos)
        self.target = CommandInput(self, Float64, "grasp/command", validate=check_target)
        self._targets_seen = 0
        self.command_msg = joint_state(MOTOR_COMMAND.names, self.frame(MOTOR_FRAME))
        self.command_pub = self.create_publisher(JointState, "motor/command", STATE_QOS)
        self.state_pub = self.create_publisher(String, "grasp/state", STATE_QOS)
        self.target_pub = self.create_publisher(Float64, "grasp/target", STATE_QOS)
        self.state_msg, self.target_msg = String(), Float64()
        self.enable_pub = EventPublisher(self, Bool, "motor/enable", consumer_progress=self.motor)
        self.brake_pub = EventPublisher(self, Bool, "brake/command", consumer_progress=self.brake)
        self.last: GraspCommand | None = None
        participant = self.start(self._step, self._publish_initial,
                                 inputs=[self.force, self.motor, self.driver, self.brake],
                                 events=[self.enable_pub, self.brake_pub], commands=[self.target])
        self.gripper_action = gripper_action.attach(self, lambda: self.params, participant.acknowledge)
        diag.Diagnostics(self, self._report)

    def _retune(self, params: Any) -> None:
        self.params = params
        self.controller.retune(params)

    def _on_full_scale(self, full_scale: SensorFullScale) -> None:
        self.full_scale = full_scale

    def _inputs(self, t_ns: int) -> GraspInputs:
        force, motor, driver, brake = (self.read(i) for i in (self.force, self.motor, self.driver, self.brake))
        measured = float(force.wrench.force.z) if force is not None else 0.0
        return GraspInputs(
            time=t_ns / NS_PER_S,
            force=measured,
            force_stamp=stamp_to_ns(force.header.stamp) / NS_PER_S if force is not None else -1.0,
            force_saturated=saturated(measured, self.full_scale),
            motor_angle=float(motor.position[0]) if motor is not None else 0.0,
            motor_velocity=float(motor.velocity[0]) if motor is not None else 0.0,
            brake_torque=float(brake.wrench.torque.z) if brake is not None else 0.0,
            lost_steps=int(driver.position[LOST_STEPS]) if driver is not None else 0,
            motor_commanded=float(driver.position[COMMANDED]) if driver is not None else math.nan,
            motor_stamp=stamp_to_ns(motor.header.stamp) / NS_PER_S if motor is not None else -1.0,
            brake_stamp=stamp_to_ns(brake.header.stamp) / NS_PER_S if brake is not None else -1.0,
            missing=self._missing(),
        )

    def _missing(self) -> str:
        """Realtime: the inputs not received yet (lockstep steps only once every input has arrived)."""
        if self.shell.mode != "realtime":
            return ""
        return ", ".join(i.topic for i in (self.force, self.motor, self.driver, self.brake) if i.latest is None)

    def _step(self, t_from: int, t_to: int) -> None:
        command = self.target.value if self.target.received != self._targets_seen else None
        if command is not None:
            self._targets_seen = self.target.received
            self.controller.set_target(float(command.data))
        if self.gripper_action is not None:
            self.gripper_action.apply(self.controller.set_target, command is not None)
        inputs = self._inputs(t_to)
        before, self.last = self.last, self.controller.step(inputs)
        self._log_fault_change(before, self.last)
        if self.gripper_action is not None:
            self.gripper_action.observe(t_to, self.last, inputs.motor_angle, inputs.force)
        self._publish(t_to, self.last)

    def _log_fault_change(self, before: GraspCommand | None, now: GraspCommand) -> None:
        """A FAULT is said on the console (and the node's log) when it comes and when it clears, beside
        /diagnostics: a user watching the launch sees it without a monitor."""
        was = before.fault.kind if before is not None and before.fault is not None else None
        if now.fault is not None and now.fault.kind != was:
            self.get_logger().error(status_message(now))
        elif now.fault is None and was is not None:
            self.get_logger().info(f"fault {was.value} cleared: {now.state.value}")

    def _publish_initial(self, t_ns: int) -> None:
        """Runs the controller once at t_0; start-up handshake repeats only republish that first command."""
        if self.last is None:
            self.last = self.controller.step(initial_grasp_inputs(t_ns / NS_PER_S))
        self._publish(t_ns, self.last)

    def _publish(self, t_ns: int, cmd: GraspCommand) -> None:
        msg = fill_joint_state(self.command_msg, t_ns, [cmd.motor_target], [cmd.speed_limit], [0.0])
        self.command_pub.publish(msg)
        self.state_msg.data = cmd.state.value  # filled in place: publish serializes (or copies) at once
        self.state_pub.publish(self.state_msg)
        if listened(self.target_pub):  # observation only: filled only for a subscriber
            self.target_msg.data = float(cmd.force_target)
            self.target_pub.publish(self.target_msg)
        enable, brake = BOOLS[cmd.motor_enabled], BOOLS[cmd.brake_engaged]
        if self.shell.mode == "lockstep":  # changes reach the consumers exactly one step later
            self.enable_pub.offer(enable)
            self.brake_pub.offer(brake)
        else:
            self.enable_pub.publish_now(enable)
            self.brake_pub.publish_now(brake)

    def _report(self) -> diag.Report:
        cmd = self.last
        if cmd is None:
            return diag.OK, "starting", {}
        d = cmd.diagnostics
        rejected = sum(i.rejected for i in (self.force, self.motor, self.driver, self.brake)) + self.target.rejected
        corrected = rejected or d.rejected_targets or d.clamped_targets
        level = diag.ERROR if cmd.fault is not None else (diag.WARN if corrected or cmd.waiting else diag.OK)
        return level, status_message(cmd), {
            "state": cmd.state.value,
            **fault_values(cmd),
            "controller": self.choice.controller,
            "targets_received": self.target.received,
            "force_target": round(cmd.force_target, 3),
            "slip": d.slips,
            "regrips": d.regrips,
            "resqueezes": d.resqueezes,
            "stall": d.stalls,
            "stale_input": d.stale_faults,
            "lost_step_faults": d.lost_step_faults,
            "rejected_targets": d.rejected_targets + self.target.rejected,
            "clamped_targets": d.clamped_targets,
            "rejected_inputs": rejected,
        }


def main(argv: list[str] | None = None) -> int:
    """The ``grasp_controller`` executable."""
    return run_node("grasp_controller", GraspControllerNode, argv)
