"""``prosthesis plot BAG -o out.png``: one recorded grasp on shared time axes (matplotlib, Agg).

Panels, top to bottom (a panel whose topics are not in the bag is left out and named in a note):
grip force ``fingertip/wrench`` force.z with the target ``grasp/command``; finger joint angles
``joint_states``; motor angle ``motor/joint_states``; phase currents ``motor/phases`` position;
brake holding torque ``brake/state`` torque.z; controller state ``grasp/state`` as a step plot.
Time is the receive timestamp in seconds since the first message of the bag (sim time when the recorder
ran with use_sim_time). Topics are found by their contract names in ``--namespace`` or, without it,
in whatever single namespace the bag holds.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from prosthesis_stack.bags.reader import BagError, open_bag
from prosthesis_stack.bags.topics import GRASP_STATES, resolve_name


@dataclass
class Series:
    """Samples of one line: t [s], y, and the legend label."""

    label: str
    t: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)


@dataclass
class RunData:
    """Everything the plot shows, by relative contract topic."""

    series: dict[str, dict[str, Series]] = field(default_factory=dict)
    states: list[tuple[float, str]] = field(default_factory=list)
    topics_found: dict[str, str] = field(default_factory=dict)

    def add(self, topic: str, label: str, t: float, y: float) -> None:
        """Append one sample ``(t, y)`` to the series ``label`` of ``topic``."""
        s = self.series.setdefault(topic, {}).setdefault(label, Series(label))
        s.t.append(t)
        s.y.append(y)


WRENCH_FORCE_Z: Callable[[Any], float] = lambda m: float(m.wrench.force.z)  # noqa: E731
WRENCH_TORQUE_Z: Callable[[Any], float] = lambda m: float(m.wrench.torque.z)  # noqa: E731

PLOTTED = (
    "fingertip/wrench",
    "grasp/command",
    "joint_states",
    "motor/joint_states",
    "motor/phases",
    "brake/state",
    "grasp/state",
)


def find_topics(bag_topics: dict[str, str], namespace: str | None) -> dict[str, str]:
    """Relative contract name -> recorded full name."""
    found: dict[str, str] = {}
    for rel in PLOTTED:
        if namespace is not None:
            full = resolve_name(rel, namespace)
            if full in bag_topics:
                found[rel] = full
            continue
        matches = sorted(t for t in bag_topics if t == "/" + rel or t.endswith("/" + rel))
        # prefer the shortest (a namespaced motor/joint_states also ends with /joint_states)
        matches = [t for t in matches if not t.endswith("/motor/" + rel) or rel.startswith("motor/")]
        if len(matches) > 1:
            msg = f"bag holds {rel} in several namespaces ({', '.join(matches)}); choose one with --namespace"
            raise BagError(msg)
        if matches:
            found[rel] = matches[0]
    return found


def load_run(path: Path | str, namespace: str | None = None) -> RunData:
    """Read the plotted topics of a bag into time series."""
    data = RunData()
    with open_bag(path) as bag:
        found = find_topics(bag.topics, namespace)
        data.topics_found = found
        by_full = {full: rel for rel, full in found.items()}
        t0: int | None = None
        summary = bag.summary()
        t0 = summary.start_ns
        for m in bag.messages(set(by_full)):
            rel = by_full[m.topic]
            t = (m.timestamp_ns - t0) / 1e9
            msg: Any = m.msg
            if rel == "fingertip/wrench":
                data.add(rel, "measured force.z", t, WRENCH_FORCE_Z(msg))
            elif rel == "brake/state":
                data.add(rel, "holding torque", t, WRENCH_TORQUE_Z(msg))
            elif rel == "grasp/command":
                data.add(rel, "target", t, float(msg.data))
            elif rel == "grasp/state":
                data.states.append((t, str(msg.data)))
            else:  # JointState topics
                for i, name in enumerate(msg.name):
                    if i < len(msg.position):
                        data.add(rel, str(name), t, float(msg.position[i]))
    return data


@dataclass(frozen=True)
class Panel:
    """One subplot: its title, y label and the topics it draws."""
    title: str
    ylabel: str
    topics: tuple[str, ...]


PANELS: tuple[Panel, ...] = (
    Panel("Grip force (fingertip sensor) and target", "force [N]", ("fingertip/wrench", "grasp/command")),
    Panel("Finger joint angles", "angle [rad]", ("joint_states",)),
    Panel("Motor rotor angle", "angle [rad]", ("motor/joint_states",)),
    Panel("Motor phase currents", "current [A]", ("motor/phases",)),
    Panel("Brake holding torque", "torque [N·m]", ("brake/state",)),
    Panel("Grasp controller state", "state", ("grasp/state",)),
)


def plot_run(data: RunData, output: Path | str, title: str = "") -> list[str]:
    """Write the figure; returns the notes about panels left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown: list[Panel] = []
    notes: list[str] = []
    for panel in PANELS:
        has = any(t in data.series for t in panel.topics) or (panel.topics == ("grasp/state",) and data.states)
        if has:
            shown.append(panel)
        else:
            notes.append(f"{panel.title}: no {' / '.join(panel.topics)} in bag")
    if not shown:
        msg = "bag holds none of the plotted topics (" + ", ".join(PLOTTED) + ")"
        raise BagError(msg)

    fig, axes = plt.subplots(len(shown), 1, sharex=True, figsize=(11, 2.3 * len(shown) + 0.8), squeeze=False)
    for ax, panel in zip(axes[:, 0], shown, strict=True):
        if panel.topics == ("grasp/state",):
            names = list(GRASP_STATES) + sorted({s for _, s in data.states} - set(GRASP_STATES))
            idx = [names.index(s) for _, s in data.states]
            ax.step([t for t, _ in data.states], idx, where="post", color="tab:purple", label="state")
            ax.set_yticks(range(len(names)), names)
            ax.set_ylim(-0.5, len(names) - 0.5)
        else:
            for topic in panel.topics:
                for s in data.series.get(topic, {}).values():
                    label = s.label if topic != "grasp/command" else "target (grasp/command)"
                    if topic == "grasp/command":
                        ax.step(s.t, s.y, where="post", linestyle="--", color="black", label=label)
                    else:
                        ax.plot(s.t, s.y, linewidth=1.2, label=label)
            ax.legend(loc="best", fontsize=8, ncol=3, framealpha=0.8)
        ax.set_title(panel.title, fontsize=10, loc="left")
        ax.set_ylabel(panel.ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time since bag start [s]")
    if title:
        fig.suptitle(title, fontsize=11)
    if notes:
        fig.text(0.01, 0.005, "Not shown: " + "; ".join(notes), fontsize=8, color="dimgray", va="bottom")
    fig.tight_layout(rect=(0, 0.03 if notes else 0, 1, 1))
    fig.savefig(output, dpi=110)
    plt.close(fig)
    return notes


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``prosthesis plot``."""
    parser.add_argument("bag", help="bag directory")
    parser.add_argument("-o", "--output", default="run.png", help="PNG to write (default run.png)")
    parser.add_argument("--namespace", default=None, help="finger namespace (default: the one in the bag)")
    parser.add_argument("--title", default=None, help="figure title (default: the bag name)")


def run(args: argparse.Namespace) -> int:
    """Plot a recorded run into a PNG; exit 2 when the bag is unusable."""
    try:
        data = load_run(args.bag, args.namespace)
        notes = plot_run(data, args.output, args.title if args.title is not None else Path(args.bag).name)
    except (BagError, OSError, ValueError) as err:
        print(f"prosthesis plot: error: {err}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"prosthesis plot: note: {note}", file=sys.stderr)
    print(f"wrote {args.output}")
    return 0
