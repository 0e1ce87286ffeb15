"""Smoke test of ``prosthesis bench``: it runs and writes exactly the documented keys. No timing assertions."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from prosthesis_stack.bench import CPU_KEYS, KEYS

DOCS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


@pytest.mark.graph
@pytest.mark.slow
def test_bench_quick_writes_the_documented_keys(ros_domain: int, tmp_path: Path) -> None:
    out = tmp_path / "out.json"
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.run([sys.executable, "-m", "prosthesis_stack.cli.main", "bench", "--quick", "--json",
                           str(out)], env=env, capture_output=True, text=True, timeout=400, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(out.read_text())
    assert set(report) == {*KEYS, "machine", "notes"}
    notes = report["notes"]
    for key in CPU_KEYS:  # pure CPU, no graph: nothing on a loaded machine excuses a missing figure
        assert isinstance(report[key], int | float) and report[key] > 0.0, f"{key} = {report[key]!r}: {notes.get(key)}"
    for key in KEYS:
        value = report[key]
        if value is None:
            assert isinstance(notes.get(key), str) and notes[key], f"{key} is null without a reason"
        else:
            assert isinstance(value, int | float) and math.isfinite(value), f"{key} = {value!r}"


def test_the_pure_cpu_keys_are_keys() -> None:
    assert set(CPU_KEYS) <= set(KEYS)


def test_every_key_is_documented() -> None:
    text = DOCS.read_text(encoding="utf-8")
    for key in KEYS:
        assert f"`{key}`" in text, f"{key} is missing from docs/benchmarks.md"
