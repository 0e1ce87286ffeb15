"""Golden bags for ``prosthesis regress``: record the standard scenarios through the real lockstep graph.

``python -m prosthesis_stack.bags.golden OUTDIR [--scenario NAME ...] [--decimate N]`` writes one bag per
scenario into ``OUTDIR/<name>`` (rosbag2, MCAP with zstd chunk compression, readable by ``ros2 bag``):

1. the scenario runs through :func:`record_scenario` (``run_scenario`` with ``GraphSpec(record=...)``): the
   recorder is a lockstep participant, so the bag holds every step from t_0 to the end, stamped by
   ``header.stamp`` (see :mod:`prosthesis_stack.nodes.bag_recorder`);
2. :func:`compact` rewrites it small: the contract topics of the finger (not ``/diagnostics``), stamped state
   topics and ``/clock`` every ``decimate``-th step (plus the last step), unstamped per-step topics
   (``grasp/state``, ``brake/command``, ``motor/enable``) only when their value changes, every
   ``grasp/command`` (the input ``regress`` replays). ``regress`` aligns by stamp, so it compares the fresh
   full-rate run at the golden's steps.

The scenario, the decimation and the graph's parameter overrides are stored in metadata.yaml ``custom_data``
(``prosthesis_stack.golden.*``). ``regress`` reads the inputs from the messages themselves and runs the fresh
graph with the recorded overrides (``OVERRIDES_KEY``), so a golden of a non-default configuration replays in
that configuration.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from prosthesis_stack import registry
from prosthesis_stack.bags.reader import BagError, BagReader
from prosthesis_stack.bags.topics import default_topics, resolve_name
from prosthesis_stack.bags.writer import jazzy_typestore
from prosthesis_stack.reference import Scenario

if TYPE_CHECKING:
    from prosthesis_stack.graph import GraphSpec
    from prosthesis_stack.graph_run import GraphRun

NS_PER_S = 1_000_000_000

#: the standard scenarios, shortened so a regress run takes seconds (same shapes as prosthesis_stack.reference)
GOLDEN_SCENARIOS: dict[str, Scenario] = {
    # close to 20 N (HOLDING at ~0.79 s), release at 1.0 s, OPEN again at ~1.68 s
    "grasp_hold_release": Scenario(duration=1.8, commands=((0.05, 20.0), (1.0, 0.0)), name="grasp_hold_release"),
    # close to the 70 N limit: HOLDING at ~1.2 s
    "max_grip": Scenario(duration=1.4, commands=((0.05, 70.0),), name="max_grip"),
    # a creeping foam (GOLDEN_OVERRIDES): HOLDING at ~1.1 s, one re-squeeze at ~2.7 s, release at 3.4 s
    "hold_creep": Scenario(duration=3.6, commands=((0.05, 20.0), (3.4, 0.0)), name="hold_creep"),
}
#: parameter overrides a golden scenario is recorded with (the command line's --set wins)
GOLDEN_OVERRIDES: dict[str, dict[str, dict[str, Any]]] = {"hold_creep": {"phalanx_dynamics": {"object": "firm_foam"}}}

OVERRIDES_KEY = "prosthesis_stack.golden.overrides"  # custom_data: JSON {node: {param: value}}
DEFAULT_DECIMATION = 5
#: unstamped per-step topics: a golden bag keeps their changes only
EVENT_TOPICS = ("grasp/state", "brake/command", "motor/enable")


def recorded_topics(namespace: str) -> list[str]:
    """What a regress/golden run records: the recorded interface topics of ``namespace`` and /clock, no
    /diagnostics."""
    return [name for name in default_topics(namespace) if name != "/diagnostics"]


def record_scenario(spec: GraphSpec, scenario: Scenario, *, diagnostics: bool = False, patience: float = 60.0,
                    **kwargs: Any) -> GraphRun:
    """:func:`~prosthesis_stack.graph_run.run_scenario` (which stops the graph only once every participant,
    the recorder included, finished the last step) with the recording and timeouts a golden bag needs.

    ``spec.record`` must be set; the recorder records :func:`recorded_topics` (with ``diagnostics``: its
    default list, /diagnostics included) unless ``spec.overrides`` names its ``topics``. ``patience`` [s]
    raises the wall-clock timeouts of the lockstep (sim_clock ``participant_timeout``, every node's and the
    recorder's ``input_timeout``) unless ``spec.overrides`` sets them: on a loaded machine a process can stall
    for seconds, and a node that steps without a late input (or a dropped participant) is no longer
    deterministic, which is what a golden or a regression run needs.
    """
    from prosthesis_stack.graph_run import run_scenario

    if not spec.record:
        msg = "record_scenario needs GraphSpec.record"
        raise ValueError(msg)
    overrides = {k: dict(v) for k, v in spec.overrides.items()}
    (recorder,) = registry.names("recorder")
    (clock,) = registry.names("clock")
    rec = overrides.setdefault(recorder, {})
    rec.setdefault("input_timeout", patience)
    overrides.setdefault(clock, {}).setdefault("participant_timeout", patience)
    for node in registry.names(*registry.FINGER_ROLES):
        overrides.setdefault(node, {}).setdefault("input_timeout", patience)
    if not diagnostics:
        rec.setdefault("topics", [t for ns in spec.namespaces() for t in recorded_topics(ns)])
    return run_scenario(replace(spec, overrides=overrides), scenario, **kwargs)


def compact(src: Path | str, dst: Path | str, *, namespace: str = "/finger", decimate: int = DEFAULT_DECIMATION,
            custom: dict[str, str] | None = None) -> dict[str, int]:
    """Rewrite bag ``src`` into a small MCAP bag ``dst`` (see the module docstring); topic -> messages kept."""
    if decimate < 1:
        msg = f"decimate = {decimate} must be >= 1"
        raise ValueError(msg)
    wanted = set(recorded_topics(namespace))
    events = {resolve_name(t, namespace) for t in EVENT_TOPICS}
    commands = resolve_name("grasp/command", namespace)
    with BagReader(src) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        end_ns = max((m.timestamp_ns for m in reader.raw_messages([c.topic for c in conns])), default=0)
        step_ns = _step_ns(reader)
        keep_every = decimate * step_ns
        writer = Writer(Path(dst), version=9, storage_plugin=StoragePlugin.MCAP)
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (custom or {}).items():
            writer.set_custom_data(key, value)
        writer.open()
        try:
            out = {}
            for conn in sorted(conns, key=lambda c: c.topic):
                ext = conn.ext
                qos = list(ext.offered_qos_profiles) if isinstance(ext, ConnectionExtRosbag2) else []
                out[conn.topic] = writer.add_connection(conn.topic, conn.msgtype, typestore=jazzy_typestore(),
                                                        offered_qos_profiles=qos)
            counts = dict.fromkeys(out, 0)
            last: dict[str, bytes] = {}
            for m in reader.raw_messages(list(out)):
                if m.topic in events:
                    if last.get(m.topic) == m.data:
                        continue
                    last[m.topic] = m.data
                elif m.topic != commands and m.timestamp_ns % keep_every and m.timestamp_ns != end_ns:
                    continue
                writer.write(out[m.topic], m.timestamp_ns, m.data)
                counts[m.topic] += 1
        finally:
            writer.close()
    return counts


def _step_ns(reader: BagReader) -> int:
    """The lockstep step of a bag: the smallest difference between consecutive /clock messages (1 ms)."""
    stamps = [m.timestamp_ns for m, _ in zip(reader.raw_messages(["/clock"]), range(50), strict=False)]
    diffs = [b - a for a, b in itertools.pairwise(stamps) if b > a]
    return min(diffs) if diffs else 1_000_000


def make_golden(outdir: Path | str, name: str, scenario: Scenario, *, decimate: int = DEFAULT_DECIMATION,
                namespace: str = "/finger", log_dir: str | None = None, composed: bool = False,
                overrides: dict[str, dict[str, Any]] | None = None,
                progress: Callable[[str], None] = print) -> Path:
    """Record ``scenario`` through the lockstep graph and write the compact golden bag ``outdir/name``."""
    from prosthesis_stack.graph import GraphSpec

    dst = Path(outdir) / name
    if dst.exists():
        msg = f"{dst} exists; remove it first"
        raise FileExistsError(msg)
    with tempfile.TemporaryDirectory(prefix="prosthesis_golden_") as tmp:
        raw = Path(tmp) / "raw"
        spec = GraphSpec(record=str(raw), namespace=namespace, log_dir=log_dir, composed=composed,
                         overrides=dict(overrides or {}))
        run = record_scenario(spec, scenario)
        custom = {
            "prosthesis_stack.golden.scenario": json.dumps(
                {"name": name, "duration": scenario.duration, "commands": [list(c) for c in scenario.commands]}),
            "prosthesis_stack.golden.decimation": str(decimate),
            "prosthesis_stack.golden.namespace": namespace,
            OVERRIDES_KEY: json.dumps(overrides or {}, sort_keys=True),
        }
        counts = compact(raw, dst, namespace=namespace, decimate=decimate, custom=custom)
    size = sum(f.stat().st_size for f in dst.iterdir())
    progress(f"{dst}: {scenario.duration} s of sim time in {run.wall_time:.1f} s wall, "
             f"{sum(counts.values())} messages, {size / 1024:.0f} KiB")
    return dst


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m prosthesis_stack.bags.golden``: record the golden bags; exit 2 on an unusable input."""
    parser = argparse.ArgumentParser(prog="python -m prosthesis_stack.bags.golden", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("outdir", help="folder for the golden bags (one bag directory per scenario)")
    parser.add_argument("--scenario", action="append", choices=sorted(GOLDEN_SCENARIOS),
                        help="scenario to record (repeatable; default: all)")
    parser.add_argument("--decimate", type=int, default=DEFAULT_DECIMATION,
                        help=f"keep every N-th step of the state topics (default {DEFAULT_DECIMATION})")
    parser.add_argument("--log-dir", help="keep the node logs here")
    parser.add_argument("--composed", action="store_true", help="run the graph in one process (same results)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="parameter override for the graph, stored in the bag for regress (repeatable)")
    args = parser.parse_args(argv)
    from prosthesis_base.ros.runtime import default_to_loopback
    from prosthesis_stack.overrides import parse_overrides

    default_to_loopback()
    Path(args.outdir).mkdir(parents=True, exist_ok=True)
    try:
        overrides = parse_overrides(args.overrides)
        for name in args.scenario or sorted(GOLDEN_SCENARIOS):
            recorded = {node: dict(values) for node, values in GOLDEN_OVERRIDES.get(name, {}).items()}
            for node, values in overrides.items():
                recorded.setdefault(node, {}).update(values)
            make_golden(args.outdir, name, GOLDEN_SCENARIOS[name], decimate=args.decimate, log_dir=args.log_dir,
                        composed=args.composed, overrides=recorded)
    except (BagError, FileExistsError, ValueError) as err:
        print(f"golden: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
