"""All nodes of a graph in one process with one executor (``prosthesis bringup --composed``).

Run as ``python -m prosthesis_control.composed PLAN.json`` where the plan lists name, namespace and params-file
of every node (written by :class:`prosthesis_control.graph.Graph`).
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.utilities import try_shutdown

from prosthesis_sim.errors import ConfigError, ParameterError
from prosthesis_sim.nodes.guard import failed
from prosthesis_sim.nodes.runtime import EXIT_BAD_CONFIG, default_to_loopback, make_executor, spin


def build(plan: list[dict[str, str]]) -> list[Node]:
    from prosthesis_control.graph import NODE_CLASSES

    nodes: list[Node] = []
    for item in plan:
        module, cls_name = NODE_CLASSES[item["name"]].split(":")
        cls = getattr(importlib.import_module(module), cls_name)
        args = ["--ros-args", "--params-file", item["params_file"]]
        nodes.append(cls(namespace=item["namespace"], cli_args=args))
    return nodes


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    default_to_loopback()
    plan = json.loads(Path(args[0]).read_text())
    rclpy.init()
    try:
        try:
            nodes = build(plan)
        except (ParameterError, ConfigError) as exc:
            print(f"composed: {exc}", file=sys.stderr)
            return EXIT_BAD_CONFIG
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        try:
            spin(executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            for node in nodes:
                node.destroy_node()
        return 1 if failed() else 0
    finally:
        try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
