"""The closed loop's configuration: the plant's parameters plus the controller's and the lockstep step."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from prosthesis_base import config
from prosthesis_base.shell_params import ClockParams
from prosthesis_control.controller import ControllerChoice
from prosthesis_control.grasp import GraspParams
from prosthesis_sim.plant import Overrides, PlantConfig, node_values
from prosthesis_stack import registry
from prosthesis_stack.node_params import check_shared, split_params


@dataclass(frozen=True)
class SystemConfig(PlantConfig):
    """Plant + controller + lockstep macro step, as the graph's nodes get them from the same params-files.

    ``controller`` picks the controller the in-process reference runs (the ``controller`` parameter of
    ``grasp_controller``); ``grasp`` parameterises it.
    """

    grasp: GraspParams = field(default_factory=GraspParams, metadata={"node": "grasp_controller"})
    controller: ControllerChoice = field(default_factory=ControllerChoice, metadata={"node": "grasp_controller"})
    step: float = 1e-3

    @classmethod
    def from_files(
        cls,
        files: Sequence[str | Path] = (),
        overrides: Overrides | None = None,
        *,
        defaults: bool = True,
    ) -> SystemConfig:
        """The shipped presets (unless ``defaults=False``), then ``files``, then per-node ``overrides``.

        Every node's values are checked as the bring-up checks them (unknown names, ranges, shared ``/**``
        parameters the nodes must agree on) before the models are built.
        """
        merged = config.merge([*(registry.preset_paths() if defaults else []), *files])
        finger = node_values(merged, registry.names(*registry.FINGER_ROLES), overrides)
        shared = merged.get(config.WILDCARD, {}).keys()
        for node, values in finger.items():
            split_params(node, values, shared)
        check_shared("the in-process reference", finger, shared)
        clock = split_params("sim_clock", node_values(merged, ["sim_clock"], overrides)["sim_clock"], shared)
        return cls(**cls.section_fields(merged, overrides), step=clock[ClockParams].step)
