"""Linearized model about a holding equilibrium (eq. 3-6, corrected) against the nonlinear model."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pytest
from scipy import signal

from prosthesis_sim.design import tf as tf_cli
from prosthesis_sim.models import linear
from prosthesis_sim.models.stepper import stepper_preset


def test_small_oscillation_frequency_matches_linear_model_within_one_percent() -> None:
    motor, driver = stepper_preset("nema17_17hs4401")
    t, theta, _step, t_switch = linear.nonlinear_step_response(motor, driver, duration=0.03)
    wd_nonlinear, _ = linear.ringing(t, theta, start=t_switch + 5 * driver.current_loop_time_constant)
    lin = linear.modal(linear.current_driven_tf(motor, driver.current_limit))
    wd_linear = lin.natural_frequency * math.sqrt(1 - lin.damping_ratio ** 2)
    assert wd_nonlinear == pytest.approx(wd_linear, rel=0.01), (
        "for small angles the magnet is the spring K = Km I Nr (+ detent): ringing at sqrt(K/J)")


def test_nemas_ringing_is_near_the_catalogue_306_hz() -> None:
    motor, driver = stepper_preset("nema17_17hs4401")
    no_detent = linear.natural_frequency(motor.__class__(**{**motor.__dict__, "detent_torque": 0.0}),
                                         driver.current_limit)
    assert no_detent / (2 * math.pi) == pytest.approx(306, rel=0.02), "sqrt(Km I Nr / J) = 306 Hz at 1.5 A"


def test_frequency_response_of_nonlinear_model_matches_linear() -> None:
    motor, driver = stepper_preset("pm48")
    model = linear.load_tf(motor, driver.current_limit)
    wn = linear.natural_frequency(motor, driver.current_limit) / (2 * math.pi)
    for f, gain, phase in linear.nonlinear_frequency_response(motor, driver, [wn / 3, wn * 2]):
        _, h = signal.freqresp(model, [2 * math.pi * f])
        assert gain == pytest.approx(abs(h[0]), rel=0.03), f"small-signal gain at {f:.0f} Hz"
        assert math.remainder(phase - float(math.atan2(h[0].imag, h[0].real)), 2 * math.pi) == pytest.approx(
            0.0, abs=0.05), f"small-signal phase at {f:.0f} Hz"


def test_paper_transfer_function_is_unstable_but_the_physics_is_not() -> None:
    motor, driver = stepper_preset("pm48")
    paper = linear.modal(linear.paper_tf(motor))
    assert not paper.stable and any(p.real == pytest.approx(1.0) for p in paper.poles), "(s - 1) puts a pole at +1"
    for system in (linear.current_driven_tf(motor, driver.current_limit), linear.current_loop_tf(motor, driver),
                   linear.voltage_driven_load_tf(motor, driver.current_limit)):
        assert linear.modal(system).stable, "a held stepper is a stable spring-mass system"


def test_back_emf_damps_the_voltage_driven_motor() -> None:
    motor, driver = stepper_preset("nema17_17hs4401")
    current = linear.modal(linear.load_tf(motor, driver.current_limit))
    voltage = linear.modal(linear.voltage_driven_load_tf(motor, driver.current_limit))
    assert voltage.damping_ratio > current.damping_ratio, "back-EMF currents add electrical damping Km^2/R"


def test_design_tf_writes_the_comparison_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    tf_cli.add_arguments(parser)
    out = tmp_path / "sub" / "tf.png"
    assert tf_cli.run(parser.parse_args(["--preset", "pm48", "-o", str(out), "--points", "2"])) == 0
    text = capsys.readouterr().out
    assert out.stat().st_size > 10_000, "a Bode + step comparison plot is written"
    assert "s - 1" in text and "UNSTABLE" in text and "damping ratio" in text
