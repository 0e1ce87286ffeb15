"""One regression: the golden's scenario through a fresh lockstep graph, recorded and compared."""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from prosthesis_base.errors import ConfigError, ParameterError
from prosthesis_stack.bags.golden import record_scenario
from prosthesis_stack.bags.regress.bagdata import NS_PER_S, detect_namespace, read_bag
from prosthesis_stack.bags.regress.compare import Check, compare
from prosthesis_stack.bags.regress.errors import RegressError
from prosthesis_stack.bags.regress.scenario import extract_scenario, recorded_overrides
from prosthesis_stack.bags.regress.tolerances import Rule, load_tolerances
from prosthesis_stack.bags.topics import resolve_name
from prosthesis_stack.graph import GraphSpec
from prosthesis_stack.overrides import merge_overrides
from prosthesis_stack.reference import Scenario


@dataclass
class Outcome:
    """What one regression found, and what it ran."""

    checks: list[Check]
    scenario: Scenario
    namespace: str
    overrides: dict[str, dict[str, Any]]
    wall_time: float
    steps: int
    fresh_bag: Path | None

    @property
    def passed(self) -> bool:
        """No check failed (skipped ones do not count)."""
        return all(c.status != "FAIL" for c in self.checks)


def regress_golden(
    golden_path: Path | str,
    *,
    tolerances: Mapping[str, Mapping[str, Rule]] | None = None,
    namespace: str | None = None,
    overrides: dict[str, dict[str, Any]] | None = None,
    params_files: Sequence[str] = (),
    until: float | None = None,
    keep: Path | str | None = None,
    composed: bool = False,
    log_dir: str | None = None,
) -> Outcome:
    """Run the regression of one golden bag (:mod:`prosthesis_stack.bags.regress`). Raises BagError/RegressError."""
    from prosthesis_stack.graph_run import GraphError

    golden_path = Path(golden_path)
    table = dict(tolerances) if tolerances is not None else load_tolerances()
    ns = "/" + (namespace or detect_namespace(golden_path)).strip("/")
    topics = [resolve_name(t, ns) for t in {*table, "grasp/command"}]
    golden = read_bag(golden_path, topics)
    scenario = extract_scenario(golden, ns, until)
    end_ns = golden.start_ns() + round(scenario.duration * NS_PER_S)
    overrides = merge_overrides(recorded_overrides(golden), overrides or {})
    with tempfile.TemporaryDirectory(prefix="prosthesis_regress_") as tmp:
        folder = Path(keep) if keep is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        bag = folder / "fresh"
        if bag.exists():
            msg = f"{bag} exists; remove it or give another --keep folder"
            raise RegressError(msg)
        spec = GraphSpec(record=str(bag), namespace=ns, overrides=overrides, params_files=list(params_files),
                         composed=composed, log_dir=log_dir)
        # two steps past the golden's end: the recorder (a lockstep participant) then surely holds every message
        # of the last compared step when the graph is stopped
        margin = replace(scenario, duration=scenario.duration + 2 * spec.step)
        try:
            run = record_scenario(spec, margin)
        except (GraphError, ParameterError, ConfigError) as err:
            msg = f"the fresh run failed: {' '.join(str(err).split())}"
            raise RegressError(msg) from err
        fresh = read_bag(bag, topics)
        checks = compare(golden, fresh, table, ns, end_ns)
        steps = max(sum(t <= end_ns for t in fresh.clock) - 1, 0)
    return Outcome(checks, scenario, ns, overrides, run.wall_time, steps, bag if keep is not None else None)
