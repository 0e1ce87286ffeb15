"""Each finger's ``robot_description``: its URDF from the parameters its phalanx_dynamics gets, and the viewers
(robot_state_publisher, RViz) a launch file may start beside the graph.

No rclpy and no launch here: :mod:`prosthesis_stack.graph` hands every finger's URDF to its ``robot_description``
node, and a launch file turns :func:`viewers` into actions.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from prosthesis_base import config
from prosthesis_base.frames import PALM, frame_id, frame_prefix
from prosthesis_base.params import from_mapping
from prosthesis_sim.models.kinematics.params import FingerParams
from prosthesis_sim.models.urdf import finger_urdf

DESCRIBED_BY = "phalanx_dynamics"
"""The node whose parameters (:class:`FingerParams`) the URDF describes."""
PARAMETER = "robot_description"
"""The URDF's parameter name, on the ``robot_description`` node as on robot_state_publisher."""
RVIZ_CONFIG = "finger.rviz"
"""The shipped RViz configuration (``config/``): the robot model and TF of the fingers."""


def urdf_of(values: Mapping[str, Any]) -> str:
    """The URDF of the finger whose phalanx_dynamics has the parameters ``values`` (others are ignored)."""
    return finger_urdf(from_mapping(FingerParams, values, strict=False))


def description_params(finger: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The ``robot_description`` node's parameters for one finger (``finger``: node name -> its parameters)."""
    return {PARAMETER: urdf_of(finger[DESCRIBED_BY])}


@dataclass(frozen=True)
class Viewer:
    """A ROS node a launch file starts to show the fingers; ``missing``: why it cannot (None = it can)."""

    package: str
    executable: str
    namespace: str
    parameters: dict[str, Any] = field(default_factory=dict)
    arguments: tuple[str, ...] = ()
    missing: str | None = None


def installed(package: str, executable: str, prefix_of: Callable[[str], str]) -> str | None:
    """None when ``package``'s ``executable`` is installed (``prefix_of``: the ament index's package prefix,
    raising when the package is unknown), else the reason it is not."""
    try:
        prefix = Path(prefix_of(package))
    except (LookupError, ValueError, OSError):  # unknown package, bad name, no ament index at all
        return f"{package} is not installed (apt install ros-jazzy-{package.replace('_', '-')})"
    if not (prefix / "lib" / package / executable).is_file():
        return f"{package} has no executable {executable} under {prefix}"
    return None


def rviz_config(namespaces: Sequence[str]) -> str:
    """The shipped RViz configuration with one robot model per finger namespace (its ``robot_description``
    topic, its TF prefix), fixed to the first finger's palm."""
    doc = yaml.safe_load((config.config_dir() / RVIZ_CONFIG).read_text(encoding="utf-8"))
    manager = doc["Visualization Manager"]
    displays = manager["Displays"]
    (model,) = [d for d in displays if d["Class"] == "rviz_default_plugins/RobotModel"]
    models = [{**model, "Name": ns.strip("/") or "finger", "TF Prefix": frame_prefix(ns).rstrip("/"),
               "Description Topic": {**model["Description Topic"], "Value": f"{ns.rstrip('/')}/{PARAMETER}"}}
              for ns in namespaces]
    manager["Displays"] = [d for d in displays if d is not model] + models
    manager["Global Options"]["Fixed Frame"] = frame_id(namespaces[0], PALM)
    return yaml.safe_dump(doc, sort_keys=False)


def viewers(descriptions: Sequence[tuple[str, str]], lockstep: bool, prefix_of: Callable[[str], str],
            folder: Path) -> list[Viewer]:
    """robot_state_publisher in each finger namespace (``descriptions``: namespace, URDF) with ``frame_prefix``
    the namespace, so each finger's TF is its own tree (``finger2/palm`` ...), and one RViz on
    :func:`rviz_config` (written into ``folder``). In lockstep both run on ``/clock``."""
    sim_time = {"use_sim_time": lockstep}
    out = [Viewer("robot_state_publisher", "robot_state_publisher", ns,
                  {PARAMETER: urdf, "frame_prefix": frame_prefix(ns), **sim_time},
                  missing=installed("robot_state_publisher", "robot_state_publisher", prefix_of))
           for ns, urdf in descriptions]
    if descriptions:
        namespaces = [ns for ns, _ in descriptions]
        path = folder / RVIZ_CONFIG
        path.write_text(rviz_config(namespaces), encoding="utf-8")
        out.append(Viewer("rviz2", "rviz2", "/", dict(sim_time), ("-d", str(path)),
                          installed("rviz2", "rviz2", prefix_of)))
    return out
