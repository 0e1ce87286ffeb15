"""``--set node.param=value`` overrides: parsed against the graph's nodes, merged in layers.

One parser for every command that takes ``--set`` (``simulate``, ``regress``, the golden recorder).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import yaml

from prosthesis_base import config
from prosthesis_stack import registry

Overrides = dict[str, dict[str, Any]]


class OverrideError(ValueError):
    """A ``--set`` item that is not ``node.param=value`` for a node of the graph."""


def parse_overrides(items: Sequence[str], params_files: Sequence[str] = ()) -> Overrides:
    """``node.param=value`` strings -> ``{node: {param: value}}``; values are read as YAML (numbers, lists), and
    a whole number takes the type of the parameter's current value (``squeeze_gain=5`` is the float 5.0)."""
    merged = config.merge([*registry.preset_paths(), *params_files])
    nodes = set(registry.nodes())
    out: Overrides = {}
    for item in items:
        key, sep, text = item.partition("=")
        node, dot, param = key.strip().partition(".")
        if not sep or not dot or not node or not param:
            raise OverrideError(f"--set {item!r}: expected node.param=value (e.g. grasp_controller.squeeze_gain=10.0)")
        if node not in nodes:
            raise OverrideError(f"--set {item!r}: unknown node {node!r}; nodes are {', '.join(sorted(nodes))}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        current = config.node_params(merged, node).get(param)
        if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        out.setdefault(node, {})[param] = value
    return out


def merge_overrides(*layers: Mapping[str, Mapping[str, Any]]) -> Overrides:
    """Per-node parameter overrides, later layers winning parameter by parameter."""
    merged: Overrides = {}
    for layer in layers:
        for node, params in layer.items():
            merged.setdefault(node, {}).update(params)
    return merged
