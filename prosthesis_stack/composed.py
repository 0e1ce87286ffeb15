"""All nodes of a graph in one process with one executor (``prosthesis bringup --composed``).

Run as ``python -m prosthesis_stack.composed PLAN.json`` where the plan lists name, namespace and params-file
of every node (written by :class:`prosthesis_stack.graph.Graph`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rclpy.node import Node

from prosthesis_base.ros.runtime import run_nodes
from prosthesis_stack import registry


def build(plan: list[dict[str, str]]) -> list[Node]:
    """One node per plan item: the registry's node class in its namespace with its params-file."""
    nodes: list[Node] = []
    for item in plan:
        args = ["--ros-args", "--params-file", item["params_file"]]
        nodes.append(registry.node_class(item["name"])(namespace=item["namespace"], cli_args=args))
    return nodes


def main(argv: list[str] | None = None) -> int:
    """Run the plan file named on the command line (``python -m prosthesis_stack.composed PLAN.json``)."""
    args = sys.argv[1:] if argv is None else argv
    plan = json.loads(Path(args[0]).read_text())
    return run_nodes("composed", lambda: build(plan), [])


if __name__ == "__main__":
    sys.exit(main())
