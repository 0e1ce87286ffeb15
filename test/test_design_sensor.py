"""``prosthesis design sensor``: the 1-150 N sensor claim against the forces the closed loop produces."""

from __future__ import annotations

import math

import pytest

from prosthesis_stack.cli.main import main
from prosthesis_stack.design import sensor


def test_verdict_refutes_a_range_below_the_papers_own_holding_load() -> None:
    paper = (20.0 * 9.80665, 25.0 * 9.80665)
    text = sensor.verdict(150.0, 70.0, paper, 0.5)
    assert text.startswith("REFUTED") and "does NOT cover the paper's own 196-245 N holding load" in text, (
        "20-25 kg on the fingertip is 196-245 N: a 150 N sensor saturates")
    assert "covers every force this finger squeezes (peak 70 N)" in text
    assert sensor.verdict(300.0, 70.0, paper, 0.5).startswith("CONFIRMED")
    assert sensor.verdict(300.0, 320.0, paper, 0.5).startswith("REFUTED")


def test_required_resolution_is_the_coarsest_step_that_still_meets_the_target() -> None:
    runs = [sensor.ResolutionRun(0.05, 0.05), sensor.ResolutionRun(0.5, 0.3), sensor.ResolutionRun(1.0, math.inf),
            sensor.ResolutionRun(2.0, 0.4)]
    assert sensor.required_resolution(runs) == 0.5, "a coarser step that passes by luck after a failure does not count"
    assert math.isnan(sensor.required_resolution([sensor.ResolutionRun(0.1, 0.6)]))


def test_design_sensor_measures_forces_and_the_resolution_the_steady_error_needs(
        capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["design", "sensor", "--motors", "nema17_17hs4401", "--objects", "rigid_padded", "--targets", "20",
            "--resolutions", "0.25", "1"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    rows = {float(line.split()[2]): line.split() for line in out.splitlines() if line.startswith("nema17_17hs4401")}
    assert sorted(rows) == [20.0, 70.0], "each target plus the controller's max_grip_force"
    held_20, peak_70 = float(rows[20.0][4]), float(rows[70.0][3])
    assert held_20 == pytest.approx(20.0, abs=0.5) and 60.0 <= peak_70 <= 150.0, (
        "the default finger holds 20 N within 0.5 N and squeezes its max grip inside the 150 N range")
    assert "0.25 N -> " in out and "1 N -> inf N" in out, "a 1 N step leaves the reading hunting: never settles"
    assert "needed: a step of at most 0.25 N (10 bits over 150 N)" in out
    assert "196-245 N on the fingertip" in out
    verdict = [line for line in out.splitlines() if line.startswith(("CONFIRMED", "REFUTED"))]
    assert len(verdict) == 1 and verdict[0].startswith("REFUTED (as stated): 'sensors of 1-150 N suffice'")
