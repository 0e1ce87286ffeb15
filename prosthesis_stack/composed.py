"""All nodes of a graph in one process with one executor (``prosthesis bringup --composed``).

Run as ``python -m prosthesis_stack.composed PLAN.json [--no-intra-process]`` where the plan lists name,
namespace and params-file of every node (written by :class:`prosthesis_stack.graph.Graph`).

By default the nodes hand their messages to each other in memory (:mod:`prosthesis_base.ros.intra`, as rclcpp's
intra-process communication); DDS still carries every topic to subscribers outside the process. The recorder
takes everything from DDS, ``/clock`` included: it writes the bytes DDS carries, and its bag times of unstamped
messages (the step they arrive in) rely on them arriving in DDS order with the ticks. With
``--no-intra-process`` every message between the nodes goes through DDS, as between processes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rclpy.node import Node

from prosthesis_base.ros.intra import intra_process
from prosthesis_base.ros.runtime import run_nodes
from prosthesis_stack import registry

NO_INTRA_PROCESS = "--no-intra-process"


def build(plan: list[dict[str, str]], *, intra: bool = True) -> list[Node]:
    """One node per plan item: the registry's node class in its namespace with its params-file; with ``intra``,
    each but the recorder made to deliver to the others in memory (:func:`~prosthesis_base.ros.intra.intra_process`)."""
    nodes: list[Node] = []
    for item in plan:
        args = ["--ros-args", "--params-file", item["params_file"]]
        node_class = registry.node_class(item["name"])
        if intra and registry.executable(item["name"]).role != "recorder":
            node_class = intra_process(node_class)
        nodes.append(node_class(namespace=item["namespace"], cli_args=args))
    return nodes


def main(argv: list[str] | None = None) -> int:
    """Run the plan file named on the command line (``python -m prosthesis_stack.composed PLAN.json``)."""
    args = sys.argv[1:] if argv is None else argv
    intra = NO_INTRA_PROCESS not in args
    (plan_file,) = [a for a in args if a != NO_INTRA_PROCESS]
    plan = json.loads(Path(plan_file).read_text())
    return run_nodes("composed", lambda: build(plan, intra=intra), [])


if __name__ == "__main__":
    sys.exit(main())
