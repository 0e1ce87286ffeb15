"""The regression's outcome as text (the terminal) and as JSON (``--report``)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from prosthesis_stack.bags.regress.compare import Check
from prosthesis_stack.bags.regress.run import Outcome
from prosthesis_stack.bags.topics import relative_name

REPORT_FORMAT = "prosthesis-regress/1"


def check_json(check: Check) -> dict[str, Any]:
    """One report row (``checks[i]`` of the JSON report)."""
    return {
        "topic": check.topic, "field": check.field, "rule": check.rule.describe(), "kind": check.rule.kind,
        "tolerance": check.rule.tolerance(), "rel": check.rule.rel, "status": check.status,
        "samples": check.samples, "missing": check.missing, "violations": check.violations,
        "max_error": _finite(check.max_error), "at": check.at, "element": check.element,
        "golden": _jsonable(check.golden), "fresh": _jsonable(check.fresh),
        "first_violation": check.first_violation, "detail": check.detail,
    }


def report_json(outcome: Outcome, golden: Path) -> dict[str, Any]:
    """The ``--report`` document (format in :mod:`prosthesis_stack.bags.regress`)."""
    return {
        "format": REPORT_FORMAT,
        "result": "PASS" if outcome.passed else "FAIL",
        "golden": str(golden),
        "namespace": outcome.namespace,
        "scenario": {"duration": outcome.scenario.duration,
                     "commands": [list(c) for c in outcome.scenario.commands]},
        "overrides": outcome.overrides,
        "fresh": {"bag": str(outcome.fresh_bag) if outcome.fresh_bag else None,
                  "wall_time": round(outcome.wall_time, 3), "steps": outcome.steps},
        "checks": [check_json(c) for c in outcome.checks],
        "failed": [f"{c.topic} {c.field}" for c in outcome.checks if c.status == "FAIL"],
    }

def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "inf" if math.isinf(x) else f"{x:.4g}"
    return str(x)


def format_report(outcome: Outcome, golden: Path) -> Iterator[str]:
    """The terminal report: the run, a table of every check, one line per failure, the result."""
    sc = outcome.scenario
    cmds = ", ".join(f"{f:g} N at {t:.3f} s" for t, f in sc.commands) or "none"
    yield (f"regress {golden} (namespace {outcome.namespace}): {sc.duration:.3f} s of sim time, "
           f"commands: {cmds}")
    if outcome.overrides:
        given = (f"{n}.{p}={v!r}" for n, ps in outcome.overrides.items() for p, v in ps.items())
        yield "  overrides: " + ", ".join(given)
    steps_per_s = outcome.steps / outcome.wall_time if outcome.wall_time > 0 else 0.0
    yield f"  fresh run: {outcome.steps} steps in {outcome.wall_time:.1f} s wall ({steps_per_s:.0f} steps/s)"
    rows = [("topic", "field", "tolerance", "max error", "at [s]", "samples", "result")]
    for c in outcome.checks:
        field_name = c.field + (f"[{c.element}]" if c.element else "")
        at = f"{c.at:.3f}" if c.at is not None else "-"
        rows.append((relative_name(c.topic, outcome.namespace), field_name, c.rule.describe(), _fmt(c.max_error), at,
                     str(c.samples), c.status))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        yield "  " + "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip()
    for c in outcome.checks:
        if c.status != "FAIL":
            continue
        where = f" at {c.at:.3f} s" if c.at is not None else ""
        values = ""
        if c.rule.kind != "sequence" and c.golden is not None:
            values = f" (golden {_fmt(c.golden)}, fresh {_fmt(c.fresh)})"
        yield (f"  FAIL {relative_name(c.topic, outcome.namespace)} {c.field}"
               f"{'[' + c.element + ']' if c.element else ''}: max error {_fmt(c.max_error)}{where}{values}, "
               f"tolerance {c.rule.describe()}; {c.detail}")
    failed = sum(c.status == "FAIL" for c in outcome.checks)
    yield (f"RESULT: {'PASS' if outcome.passed else 'FAIL'} ({len(outcome.checks)} checks, {failed} failed)")
