"""The finger as a URDF, generated from its parameters: what ``robot_description`` carries and RViz draws.

The chain is the dynamics' own (:mod:`prosthesis_sim.models.kinematics`): a revolute joint per entry of
``joint_names`` (the names ``joint_states`` carries), axis +z, the MCP joint at the palm origin and each next joint
``link_lengths[i]`` along the phalanx before it; angle zero = straight along +x. Per phalanx: the mass, centre
of mass and principal inertias of :func:`~prosthesis_sim.models.phalanx.links_from_params` (a uniform rod drawn
with the diameter whose axial inertia the dynamics use); per joint: ``joint_lower`` / ``joint_upper`` as the
limits, the rest pose ``initial_angles`` as the soft lower limit (the working stop the return springs hold the
finger on), ``joint_damping`` and ``joint_friction``. The coupling rods are not in the URDF: pip and dip follow
the MCP through them, and ``joint_states`` carries every joint's angle.

Fixed frames (:mod:`prosthesis_base.frames`): ``motor_shaft`` (the drive's place in the palm is not modelled: it
coincides with ``palm``), ``fingertip`` at the pad's centre with the pad sphere (``pad_radius``), and
``fingertip_sensor`` there too; both with z out of the pad's palmar face (the flexion side, +y of the distal
phalanx), the direction of the normal grip force. Link names carry no namespace: robot_state_publisher adds
its ``frame_prefix``. URDF requires an effort and a velocity limit per joint; the drive, not the joint, bounds
both (the motor's torque, ``motor/command``'s speed limit), so both are 0 here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from prosthesis_base.frames import FINGERTIP, FINGERTIP_SENSOR, MOTOR_SHAFT, PALM
from prosthesis_base.params import param, require, validate
from prosthesis_sim.models.kinematics.params import FingerParams
from prosthesis_sim.models.phalanx import LinkInertia, links_from_params

ROBOT_NAME = "prosthesis_finger"
HALF_PI = math.pi / 2


def phalanx_links(count: int) -> tuple[str, ...]:
    """The phalanges' link names, proximal first: ``proximal``, ``middle`` ... , ``distal`` + ``_phalanx``."""
    middles = ["middle"] if count == 3 else [f"middle{k}" for k in range(1, count - 1)]
    return tuple(f"{name}_phalanx" for name in ["proximal", *middles, "distal"][:count])


def finger_urdf(finger: FingerParams) -> str:
    """The URDF of ``finger`` (module docstring), as XML text."""
    robot = ET.Element("robot", name=ROBOT_NAME)
    robot.append(ET.Comment(" generated from the finger's parameters (prosthesis urdf); SI units "))
    ET.SubElement(robot, "link", name=PALM)
    ET.SubElement(robot, "link", name=MOTOR_SHAFT)
    _fixed(robot, PALM, MOTOR_SHAFT, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    names = phalanx_links(len(finger.joint_names))
    parents = (PALM, *names[:-1])
    offsets = (0.0, *finger.link_lengths[:-1])
    for i, (link, inertia) in enumerate(zip(names, links_from_params(finger), strict=True)):
        _phalanx(robot, link, inertia)
        _joint(robot, finger, i, parents[i], link, offsets[i])
    pad = ET.SubElement(robot, "link", name=FINGERTIP)
    for kind in ("visual", "collision"):
        ET.SubElement(ET.SubElement(ET.SubElement(pad, kind), "geometry"), "sphere", radius=_num(finger.pad_radius))
    _fixed(robot, names[-1], FINGERTIP, (finger.link_lengths[-1], 0.0, 0.0), (-HALF_PI, 0.0, 0.0))
    ET.SubElement(robot, "link", name=FINGERTIP_SENSOR)
    _fixed(robot, FINGERTIP, FINGERTIP_SENSOR, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _num(value: float) -> str:
    """A float as the shortest text that reads back to the same number."""
    return repr(float(value))


def _vector(values: tuple[float, ...]) -> str:
    return " ".join(_num(v) for v in values)


def _phalanx(robot: ET.Element, name: str, inertia: LinkInertia) -> None:
    """A phalanx: its mass properties about the centre of mass, drawn as the rod they describe."""
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_vector((inertia.com, 0.0, 0.0)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(inertia.mass))
    ixx, iyy, izz = inertia.inertia
    ET.SubElement(inertial, "inertia", ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy), iyz="0", izz=_num(izz))
    radius = math.sqrt(2.0 * ixx / inertia.mass)  # the uniform rod whose axial inertia is ixx = m r^2 / 2
    for kind in ("visual", "collision"):
        shape = ET.SubElement(link, kind)
        ET.SubElement(shape, "origin", xyz=_vector((inertia.length / 2, 0.0, 0.0)), rpy=_vector((0.0, HALF_PI, 0.0)))
        ET.SubElement(ET.SubElement(shape, "geometry"), "cylinder", radius=_num(radius),
                      length=_num(inertia.length))


def _joint(robot: ET.Element, finger: FingerParams, i: int, parent: str, child: str, offset: float) -> None:
    """Joint ``i`` of the chain: revolute about +z, ``offset`` along its parent phalanx."""
    joint = ET.SubElement(robot, "joint", name=finger.joint_names[i], type="revolute")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_vector((offset, 0.0, 0.0)), rpy="0 0 0")
    ET.SubElement(joint, "axis", xyz="0 0 1")
    lower, upper = finger.joint_lower[i], finger.joint_upper[i]
    ET.SubElement(joint, "limit", lower=_num(lower), upper=_num(upper), effort="0", velocity="0")
    ET.SubElement(joint, "dynamics", damping=_num(finger.joint_damping[i]), friction=_num(finger.joint_friction[i]))
    ET.SubElement(joint, "safety_controller", soft_lower_limit=_num(finger.initial_angles[i]),
                  soft_upper_limit=_num(upper), k_position="0", k_velocity="0")


def _fixed(robot: ET.Element, parent: str, child: str, xyz: tuple[float, float, float],
           rpy: tuple[float, float, float]) -> None:
    joint = ET.SubElement(robot, "joint", name=f"{child}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_vector(xyz), rpy=_vector(rpy))


def _is_urdf(text: str) -> bool:
    try:
        return ET.fromstring(text).tag == "robot"
    except ET.ParseError:
        return False


@dataclass(frozen=True)
class RobotDescription:
    """The ``robot_description`` node's parameter: the URDF it publishes (the graph sets it per finger; the
    default is the default finger's)."""

    robot_description: str = param(finger_urdf(FingerParams()), "URDF of the finger, as `prosthesis urdf` prints it")

    def __post_init__(self) -> None:
        validate(self)
        require(_is_urdf(self.robot_description), "robot_description", self.robot_description[:40],
                "must be URDF XML (a <robot> element): prosthesis urdf prints the finger's")
