"""``prosthesis regress`` on the golden bags in test/data (each golden: one fresh lockstep run, own ROS domain)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from prosthesis_stack.bags.golden import GOLDEN_SCENARIOS
from prosthesis_stack.bags.regress.bagdata import read_bag
from prosthesis_stack.bags.regress.compare import compare
from prosthesis_stack.bags.regress.report import REPORT_FORMAT
from prosthesis_stack.bags.regress.scenario import extract_scenario
from prosthesis_stack.bags.regress.tolerances import Rule, load_tolerances
from prosthesis_stack.cli.main import main as prosthesis
from prosthesis_stack.overrides import OverrideError, merge_overrides, parse_overrides

DATA = Path(__file__).parent / "data"
GOLDENS = sorted(p for p in DATA.iterdir() if (p / "metadata.yaml").exists()) if DATA.is_dir() else []
# capfd, not capsys, where a graph runs: rclpy's EventsExecutor enables faulthandler, which needs a real stderr
CHECK_KEYS = {"topic", "field", "rule", "kind", "tolerance", "rel", "status", "samples", "missing", "violations",
              "max_error", "at", "element", "golden", "fresh", "first_violation", "detail"}


def check_report_structure(report: dict[str, Any]) -> None:
    assert report["format"] == REPORT_FORMAT
    assert report["result"] in {"PASS", "FAIL"}
    assert set(report) == {"format", "result", "golden", "namespace", "scenario", "overrides", "fresh", "checks",
                           "failed"}
    assert set(report["scenario"]) == {"duration", "commands"}
    assert set(report["fresh"]) == {"bag", "wall_time", "steps"}
    assert report["checks"], "no checks"
    for check in report["checks"]:
        assert set(check) == CHECK_KEYS, check
        assert check["status"] in {"PASS", "FAIL", "SKIP"}
    failed = [f"{c['topic']} {c['field']}" for c in report["checks"] if c["status"] == "FAIL"]
    assert report["failed"] == failed
    assert (report["result"] == "PASS") == (not failed)


def test_golden_bags_exist() -> None:
    names = {p.name for p in GOLDENS}
    assert {"grasp_hold_release", "max_grip"} <= names, f"golden bags missing in {DATA}: {names}"
    for golden in GOLDENS:
        size = sum(f.stat().st_size for f in golden.iterdir())
        assert size < 400_000, f"{golden} is {size} bytes"
        assert any(f.suffix == ".mcap" for f in golden.iterdir())


@pytest.mark.parametrize("name", sorted(GOLDEN_SCENARIOS))
def test_scenario_extracted_from_golden(name: str) -> None:
    """The inputs regress replays are the ones the golden was recorded with (commands at their steps)."""
    golden = DATA / name
    scenario = extract_scenario(read_bag(golden, ["/finger/grasp/command"]), "/finger")
    assert scenario.duration == pytest.approx(GOLDEN_SCENARIOS[name].duration, abs=1e-9)
    assert len(scenario.commands) == len(GOLDEN_SCENARIOS[name].commands)
    for got, want in zip(scenario.commands, GOLDEN_SCENARIOS[name].commands, strict=True):
        assert got == pytest.approx(want, abs=1e-9)


def test_golden_against_itself_passes_offline() -> None:
    """The comparison itself (no graph): a bag matches itself exactly, every check has samples."""
    golden = DATA / "grasp_hold_release"
    table = load_tolerances()
    topics = [f"/finger/{t}" for t in table]
    data = read_bag(golden, topics)
    checks = compare(data, data, table, "/finger", data.end_ns())
    assert {c.status for c in checks} == {"PASS"}
    assert all(c.max_error == 0.0 for c in checks)
    states = next(c for c in checks if c.topic.endswith("grasp/state")).golden
    assert [s for _, s in states] == ["OPEN", "CLOSING", "SQUEEZING", "HOLDING", "RELEASING", "OPEN"]


@pytest.mark.graph
@pytest.mark.slow
@pytest.mark.parametrize("golden", GOLDENS, ids=[p.name for p in GOLDENS])
def test_regress_passes_on_golden(golden: Path, ros_domain: int, tmp_path: Path,
                                  capfd: pytest.CaptureFixture[str]) -> None:
    report_file = tmp_path / "report.json"
    # composed (one process): several times faster on a loaded machine, and lockstep makes it bit-identical to
    # the multi-process graph the goldens were recorded with (the max errors below are 0)
    rc = prosthesis(["regress", str(golden), "--composed", "--report", str(report_file)])
    out = capfd.readouterr().out
    assert rc == 0, out
    assert "RESULT: PASS" in out
    report = json.loads(report_file.read_text())
    check_report_structure(report)
    assert report["result"] == "PASS" and report["namespace"] == "/finger"
    assert report["fresh"]["steps"] == round(report["scenario"]["duration"] * 1000)
    numeric = [c for c in report["checks"] if c["kind"] == "abs"]
    assert len(numeric) >= 7 and all(c["samples"] > 100 and c["missing"] == 0 for c in numeric)
    # lockstep is deterministic: the same code reproduces the golden run exactly
    assert all(c["max_error"] == 0.0 for c in report["checks"]), [c for c in report["checks"] if c["max_error"]]


@pytest.mark.graph
@pytest.mark.slow
def test_changed_gain_fails_naming_what_moved(ros_domain: int, tmp_path: Path,
                                              capfd: pytest.CaptureFixture[str]) -> None:
    """A slower squeeze law (squeeze_gain 30 -> 8 1/s) must fail, on the grip force and the motor angle."""
    report_file = tmp_path / "report.json"
    rc = prosthesis(["regress", str(DATA / "grasp_hold_release"), "--until", "0.75", "--composed",
                     "--set", "grasp_controller.squeeze_gain=8", "--report", str(report_file)])
    out = capfd.readouterr().out
    assert rc == 1, out
    assert "RESULT: FAIL" in out
    assert "FAIL fingertip/wrench wrench.force.z" in out
    report = json.loads(report_file.read_text())
    check_report_structure(report)
    assert report["overrides"] == {"grasp_controller": {"squeeze_gain": 8.0}}
    assert report["scenario"]["duration"] == pytest.approx(0.75)
    assert "/finger/fingertip/wrench wrench.force.z" in report["failed"]
    assert "/finger/motor/joint_states position" in report["failed"]
    force = next(c for c in report["checks"] if c["topic"] == "/finger/fingertip/wrench")
    assert force["max_error"] > 1.0 and force["violations"] > 0
    assert 0.52 < force["at"] <= 0.75  # the squeeze starts at ~0.52 s: that is where it moved
    assert force["golden"] > force["fresh"]  # the slower law has not reached the force yet
    brake = next(c for c in report["checks"] if c["topic"] == "/finger/brake/state")
    assert brake["status"] == "PASS"  # what did not move is not blamed


@pytest.mark.graph
def test_regress_replays_in_the_configuration_the_golden_was_recorded_with(
        ros_domain: int, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """A golden whose metadata says it ran with squeeze_gain 8 is replayed with 8: against data recorded at the
    default 30 that must fail where the squeeze starts, and the report shows the recorded override."""
    import yaml

    from prosthesis_stack.bags.golden import OVERRIDES_KEY

    golden = tmp_path / "relabelled"
    shutil.copytree(DATA / "grasp_hold_release", golden)
    meta_file = golden / "metadata.yaml"
    meta = yaml.safe_load(meta_file.read_text())
    meta["rosbag2_bagfile_information"]["custom_data"][OVERRIDES_KEY] = json.dumps(
        {"grasp_controller": {"squeeze_gain": 8.0}})
    meta_file.write_text(yaml.safe_dump(meta, sort_keys=False))
    report_file = tmp_path / "report.json"
    rc = prosthesis(["regress", str(golden), "--until", "0.75", "--composed", "--report", str(report_file)])
    out = capfd.readouterr().out
    assert rc == 1, out
    report = json.loads(report_file.read_text())
    assert report["overrides"] == {"grasp_controller": {"squeeze_gain": 8.0}}
    assert "/finger/fingertip/wrench wrench.force.z" in report["failed"]


def test_command_line_overrides_win_over_the_recorded_ones() -> None:
    recorded = {"grasp_controller": {"squeeze_gain": 8.0, "max_grip_force": 50.0}, "brake": {"engage_time": 0.03}}
    given = {"grasp_controller": {"squeeze_gain": 30.0}}
    assert merge_overrides(recorded, given) == {
        "grasp_controller": {"squeeze_gain": 30.0, "max_grip_force": 50.0}, "brake": {"engage_time": 0.03}}
    assert recorded["grasp_controller"]["squeeze_gain"] == 8.0, "the inputs are not modified"


def corrupt_copy(tmp_path: Path) -> Path:
    bag = tmp_path / "corrupt"
    shutil.copytree(DATA / "max_grip", bag)
    mcap = next(bag.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    data[64:] = b"\x5a" * (len(data) - 64)  # keep the magic and header, destroy every record after it
    mcap.write_bytes(bytes(data))
    return bag


@pytest.mark.parametrize("kind", ["corrupt", "missing", "not_a_bag"])
def test_unreadable_bag_exits_2(kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if kind == "corrupt":
        bag = corrupt_copy(tmp_path)
    elif kind == "missing":
        bag = tmp_path / "nothing_here"
    else:
        bag = tmp_path / "empty_dir"
        bag.mkdir()
        (bag / "readme.txt").write_text("not a bag")
    rc = prosthesis(["regress", str(bag)])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prosthesis regress: error:") and str(bag) in lines[0], err


def test_tolerance_file_merges_and_rejects(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = tmp_path / "tol.yaml"
    good.write_text("version: 1\ntopics:\n  fingertip/wrench:\n    wrench.force.z: {abs: 0.1, rel: 0.01}\n"
                    "  motor/load: null\n  joint_states:\n    velocity: {abs: 0.5}\n")
    table = load_tolerances(good)
    assert table["fingertip/wrench"]["wrench.force.z"] == Rule("abs", abs=0.1, rel=0.01)
    assert "motor/load" not in table
    assert set(table["joint_states"]) == {"position", "velocity"}  # merged field by field
    assert table["grasp/state"]["data"].kind == "sequence"
    only = tmp_path / "only.json"
    only.write_text(json.dumps({"version": 1, "replace_defaults": True,
                                "topics": {"brake/state": {"wrench.torque.z": {"exact": True}}}}))
    assert load_tolerances(only) == {"brake/state": {"wrench.torque.z": Rule("exact")}}

    bad = tmp_path / "bad.yaml"
    bad.write_text("topics:\n  fingertip/wrench:\n    wrench.force.z: {absolute: 0.5}\n")
    rc = prosthesis(["regress", str(DATA / "max_grip"), "--tolerance-file", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown key(s) absolute" in err


def test_overrides_are_parsed_and_typed() -> None:
    assert parse_overrides(["grasp_controller.squeeze_gain=8", "brake.engage_time=0.02"]) == {
        "grasp_controller": {"squeeze_gain": 8.0}, "brake": {"engage_time": 0.02}}
    assert isinstance(parse_overrides(["grasp_controller.squeeze_gain=8"])["grasp_controller"]
                      ["squeeze_gain"], float)
    with pytest.raises(OverrideError, match=r"node\.param=value"):
        parse_overrides(["squeeze_gain=8"])
    with pytest.raises(OverrideError, match="unknown node"):
        parse_overrides(["gripper.squeeze_gain=8"])
