"""Brake model: paper section 4 and Table 2, the correct ring area, coil timing, watchdog, parameters."""

from __future__ import annotations

import argparse
import math
from decimal import Decimal
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from prosthesis_base.config import node_params, read_params_file
from prosthesis_base.errors import ParameterError
from prosthesis_base.params import from_mapping
from prosthesis_sim.design import brake as design_brake
from prosthesis_sim.models.brake import (
    ENGAGED_LEVEL,
    TABLE2_PRINTED,
    Brake,
    BrakeParams,
    contact_pressure,
    paper_static_torque,
    paper_torque_from_pressure,
    paper_viscous_torque,
    ring_static_torque,
    ring_torque_from_pressure,
    ring_viscous_torque,
    table2_rows,
    table2_torque,
    uniform_wear_torque,
    wear_viscous_torque,
)

R_INT, R_OUT, MU = 0.005, 0.02, 0.3
CONFIG = Path(__file__).resolve().parents[1] / "config" / "brake.yaml"


def _no_watchdog(**changes: object) -> BrakeParams:
    return BrakeParams(command_timeout=0.0, **changes)  # type: ignore[arg-type]


# ---------------------------------------------------------------- Table 2


def test_table2_is_reproduced_to_its_printed_digits() -> None:
    for row in table2_rows():
        assert row.matches_print, (
            f"row {row.n}: computed {row.computed_x100} prints as {row.rounded_x100}, paper {row.printed_x100}"
        )


def test_table2_float_values_agree_within_half_a_printed_digit() -> None:
    for row in table2_rows():
        decimals = len(row.printed_x100.split(".")[1]) if "." in row.printed_x100 else 0
        half_digit = 0.5 * 10.0**-decimals
        assert abs(row.torque_paper * 100 - float(row.printed_x100)) <= half_digit + 1e-9, f"row {row.n}"


def test_table2_known_rows_match_the_paper_constant() -> None:
    assert table2_torque(0.005, 0.02) == pytest.approx(-2.3625, abs=1e-12), "pi p f/3 = 3e5 N/m^2 gives row 1"
    assert table2_torque(0.0075, 0.025) == pytest.approx(-4.5609375, abs=1e-12), "and row 6"


def test_table2_torque_is_negative_because_it_opposes_motion() -> None:
    assert all(Decimal(r.torque_x100) < 0 for r in TABLE2_PRINTED), "the print is negative"
    assert all(r.torque_paper < 0 and r.torque_ring < 0 for r in table2_rows()), "friction opposes motion"


def test_table2_rows_have_six_rows_in_paper_order() -> None:
    assert [r.n for r in table2_rows()] == [1, 2, 3, 4, 5, 6]


# ---------------------------------------------------------------- static torque formulas


def test_ring_torque_equals_numerical_integral_over_ring_area() -> None:
    pressure = 4.0e5
    numeric, _ = quad(lambda r: 2.0 * math.pi * r * MU * pressure * r, R_INT, R_OUT)
    assert ring_torque_from_pressure(pressure, MU, R_INT, R_OUT) == pytest.approx(numeric, rel=1e-12)
    force = pressure * math.pi * (R_OUT**2 - R_INT**2)
    assert ring_static_torque(force, MU, R_INT, R_OUT) == pytest.approx(numeric, rel=1e-12), (
        "uniform pressure p = F / ring area: the closed form is the ring integral"
    )


def test_paper_torque_equals_its_own_integral_over_pi_r_dr() -> None:
    pressure = 4.0e5
    numeric, _ = quad(lambda r: MU * pressure * math.pi * r**2, R_INT, R_OUT)
    assert paper_torque_from_pressure(pressure, MU, R_INT, R_OUT) == pytest.approx(numeric, rel=1e-12)
    force = pressure * math.pi * (R_OUT**2 - R_INT**2)
    assert paper_static_torque(force, MU, R_INT, R_OUT) == pytest.approx(numeric, rel=1e-12), (
        "the paper's closing formula is its integral with p' = F / (pi (R_out^2 - R_int^2))"
    )


def test_correct_area_torque_is_twice_the_paper_torque_for_same_clamp_force() -> None:
    for force in (10.0, 562.5):
        ratio = ring_static_torque(force, MU, R_INT, R_OUT) / paper_static_torque(force, MU, R_INT, R_OUT)
        assert ratio == pytest.approx(2.0, rel=1e-12), "pi r dr is half the ring element 2 pi r dr"
    for row in table2_rows():
        assert row.torque_ring / row.torque_paper == pytest.approx(2.0, rel=1e-12), f"row {row.n}"


def test_uniform_wear_torque_equals_integral_and_stays_below_uniform_pressure() -> None:
    force = 500.0
    c = force / (2.0 * math.pi * (R_OUT - R_INT))  # p(r) = c / r
    numeric, _ = quad(lambda r: MU * (c / r) * r * 2.0 * math.pi * r, R_INT, R_OUT)
    wear = uniform_wear_torque(force, MU, R_INT, R_OUT)
    assert wear == pytest.approx(numeric, rel=1e-12)
    assert wear < ring_static_torque(force, MU, R_INT, R_OUT), "wear moves pressure inwards: less torque"


def test_viscous_sliding_torques_equal_their_integrals() -> None:
    pressure, omega, f_vfr = 3.0e5, 50.0, 0.05
    paper, _ = quad(lambda r: f_vfr * pressure * math.pi * omega * r * r**2, R_INT, R_OUT)
    ring, _ = quad(lambda r: f_vfr * omega * r * pressure * r * 2.0 * math.pi * r, R_INT, R_OUT)
    assert paper_viscous_torque(pressure, omega, f_vfr, R_INT, R_OUT) == pytest.approx(paper, rel=1e-12)
    assert ring_viscous_torque(pressure, omega, f_vfr, R_INT, R_OUT) == pytest.approx(ring, rel=1e-12)
    force = 400.0
    c = force / (2.0 * math.pi * (R_OUT - R_INT))
    wear, _ = quad(lambda r: f_vfr * omega * r * (c / r) * r * 2.0 * math.pi * r, R_INT, R_OUT)
    assert wear_viscous_torque(force, omega, f_vfr, R_INT, R_OUT) == pytest.approx(wear, rel=1e-12)


def test_contact_pressure_is_clamp_force_over_annulus() -> None:
    assert contact_pressure(562.5, R_INT, R_OUT) == pytest.approx(562.5 / (math.pi * 3.75e-4), rel=1e-12)


# ---------------------------------------------------------------- defaults


def test_default_holding_torque_is_table2_row1_magnitude() -> None:
    p = BrakeParams()
    assert p.torque_model == "ring", "the physically correct model is the default"
    assert p.full_holding_torque == pytest.approx(2.3625, rel=1e-9), "defaults chosen for Table 2 row 1"
    assert 0.2 <= p.friction_coefficient <= 0.4, "catalogue dry friction range"
    assert Brake(p).state.holding_torque == pytest.approx(2.3625, rel=1e-9), "power off = engaged"


def test_config_file_holds_the_defaults() -> None:
    section = node_params(read_params_file(CONFIG), "brake")
    assert from_mapping(BrakeParams, section) == BrakeParams(), "one source of truth for each number"


def test_paper_model_holds_half_the_ring_torque() -> None:
    ring = Brake(BrakeParams()).state.holding_torque
    paper = Brake(BrakeParams(torque_model="paper")).state.holding_torque
    assert paper == pytest.approx(ring / 2.0, rel=1e-12), "the paper's pi r dr element halves the torque"


# ---------------------------------------------------------------- timing


def test_released_brake_holds_no_torque() -> None:
    brake = Brake(_no_watchdog(), engaged=False)
    state = brake.advance(0.001)
    assert state.holding_torque == 0.0, "magnet pull exceeds the spring: the discs are apart"
    assert state.clamp_force == 0.0 and state.engaged_fraction == 0.0


def test_brake_reaches_95_percent_within_engage_time() -> None:
    p = _no_watchdog()
    brake = Brake(p, engaged=False)
    brake.command(engage=True)
    state = brake.advance(p.engage_time)
    assert state.engaged_fraction >= ENGAGED_LEVEL - 1e-12, "engage_time is defined as the 95 % instant"
    brake = Brake(p, engaged=False)
    brake.command(engage=True)
    early = brake.advance(0.9 * p.engage_time)
    assert early.engaged_fraction < ENGAGED_LEVEL, "95 % is not reached earlier than engage_time"


def test_brake_is_at_full_torque_after_twice_the_engage_time() -> None:
    p = _no_watchdog()
    brake = Brake(p, engaged=False)
    brake.command(engage=True)
    for _ in range(round(2 * p.engage_time / 0.001)):
        state = brake.advance(0.001)
    assert state.holding_torque >= 0.99 * p.full_holding_torque, "the coil current has decayed"


def test_engaging_brake_has_an_armature_drop_delay() -> None:
    p = _no_watchdog()
    brake = Brake(p, engaged=False)
    brake.command(engage=True)
    state = brake.advance(0.9 * p.engage_dead_time)
    assert state.holding_torque == 0.0, "the magnet still out-pulls the spring while the current decays"


def test_release_takes_release_time() -> None:
    p = _no_watchdog()
    brake = Brake(p)
    brake.command(engage=False)
    before = brake.advance(0.99 * p.release_time)
    assert before.holding_torque > 0.0, "the current is still rising: the spring still clamps"
    after = brake.advance(0.011 * p.release_time)
    assert after.holding_torque == 0.0, "at release_time the magnet pull equals the spring force"


def test_advance_is_exact_for_any_step_split() -> None:
    p = _no_watchdog()
    one, many = Brake(p), Brake(p)
    one.command(engage=False)
    many.command(engage=False)
    single = one.advance(0.03)
    for _ in range(30):
        split = many.advance(0.001)
    assert split.coil_current == pytest.approx(single.coil_current, rel=1e-12), "exp integration is exact"


def test_same_commands_give_identical_states() -> None:
    def run() -> list[object]:
        brake = Brake(BrakeParams())
        out: list[object] = []
        for k in range(300):
            if k % 50 == 0:
                brake.command(engage=(k // 50) % 2 == 1)
            out.append(brake.advance(0.001))
        return out

    assert run() == run(), "no hidden state, no clock, no randomness"


def test_negative_step_is_refused() -> None:
    with pytest.raises(ValueError, match="dt"):
        Brake(BrakeParams()).advance(-0.001)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.floats(0.0, 0.05)), min_size=1, max_size=30))
def test_holding_torque_stays_between_zero_and_full(commands: list[tuple[bool, float]]) -> None:
    p = BrakeParams()
    brake = Brake(p)
    for engage, dt in commands:
        brake.command(engage)
        state = brake.advance(dt)
        assert 0.0 <= state.holding_torque <= p.full_holding_torque * (1 + 1e-12), "clamp is spring minus magnet, >= 0"


# ---------------------------------------------------------------- watchdog


def test_watchdog_engages_brake_after_command_timeout() -> None:
    p = BrakeParams(command_timeout=0.1)
    brake = Brake(p)
    brake.command(engage=False)
    released = brake.advance(0.09)
    assert released.holding_torque == 0.0 and not released.watchdog_tripped
    tripped = brake.advance(0.011)
    assert tripped.watchdog_tripped and not tripped.energized, "no command for 0.1 s: fail-safe engage"
    held = brake.advance(p.engage_time)
    assert held.engaged_fraction >= ENGAGED_LEVEL - 1e-9, "the spring clamps once the coil is off"


def test_watchdog_trips_at_the_exact_instant_inside_a_step() -> None:
    p = BrakeParams(command_timeout=0.1)
    one_step, two_steps = Brake(p), Brake(p)
    one_step.command(engage=False)
    two_steps.command(engage=False)
    state = one_step.advance(0.1 + p.engage_time)
    two_steps.advance(0.1)
    split = two_steps.advance(p.engage_time)
    assert state.watchdog_tripped and split.watchdog_tripped
    assert state.coil_current == pytest.approx(split.coil_current, rel=1e-12), "engage started at t = 0.1 s"
    assert state.engaged_fraction >= ENGAGED_LEVEL, "engaged within engage_time of the trip"


def test_regular_commands_keep_the_watchdog_quiet() -> None:
    brake = Brake(BrakeParams(command_timeout=0.1))
    for _ in range(50):
        brake.command(engage=False)
        state = brake.advance(0.01)
    assert not state.watchdog_tripped and state.holding_torque == 0.0, "a live controller may keep it released"


def test_zero_command_timeout_disables_the_watchdog() -> None:
    brake = Brake(BrakeParams(command_timeout=0.0))
    brake.command(engage=False)
    state = brake.advance(5.0)
    assert not state.watchdog_tripped and state.holding_torque == 0.0


# ---------------------------------------------------------------- sliding and energy


def test_sliding_torque_opposes_motion_and_vanishes_when_released() -> None:
    brake = Brake(BrakeParams())
    assert brake.sliding_torque(10.0) < 0.0 < brake.sliding_torque(-10.0), "viscous friction opposes omega"
    released = Brake(_no_watchdog(), engaged=False)
    released.advance(0.001)
    assert released.sliding_torque(10.0) == 0.0, "no clamp force, no pressure, no friction"


def test_sliding_torque_uses_paper_formula_with_paper_model() -> None:
    p = BrakeParams(torque_model="paper")
    brake = Brake(p)
    pressure = p.spring_force / (math.pi * (p.r_out**2 - p.r_int**2))
    expected = paper_viscous_torque(pressure, 20.0, p.viscous_friction_coefficient, p.r_int, p.r_out)
    assert brake.sliding_torque(20.0) == pytest.approx(-expected, rel=1e-12)


def test_slip_energy_is_torque_times_speed_times_time() -> None:
    brake = Brake(BrakeParams())
    gained = brake.add_slip(omega=-4.0, dt=0.01, friction_torque=2.0)
    assert gained == pytest.approx(0.08, rel=1e-12), "E = |M omega| dt (section 4)"
    brake.add_slip(omega=4.0, dt=0.01)
    expected = 0.08 + (2.3625 + abs(brake.sliding_torque(4.0))) * 4.0 * 0.01
    assert brake.state.dissipated_energy == pytest.approx(expected, rel=1e-9), "losses accumulate"


# ---------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"r_int": 0.03, "r_out": 0.02}, "r_int"),
        ({"r_int": 0.02, "r_out": 0.02}, "r_int"),
        ({"r_out": -0.02}, "r_out"),
        ({"friction_coefficient": -0.1}, "friction_coefficient"),
        ({"spring_stiffness": 0.0}, "spring_stiffness"),
        ({"spring_gap": -1e-3}, "spring_gap"),
        ({"engage_time": 0.0}, "engage_time"),
        ({"release_time": float("nan")}, "release_time"),
        ({"friction_faces": 0}, "friction_faces"),
        ({"friction_faces": 1.5}, "friction_faces"),
        ({"torque_model": "drum"}, "torque_model"),
        ({"magnet_force_ratio": 1.0}, "magnet_force_ratio"),
        ({"command_timeout": -0.1}, "command_timeout"),
        ({"viscous_friction_coefficient": -1.0}, "viscous_friction_coefficient"),
    ],
)
def test_invalid_parameters_raise_parameter_error_naming_it(changes: dict[str, object], name: str) -> None:
    with pytest.raises(ParameterError) as info:
        BrakeParams(**changes)  # type: ignore[arg-type]
    assert info.value.name == name and str(info.value).startswith(f"{name} = "), str(info.value)


def test_inner_radius_error_says_what_is_allowed() -> None:
    with pytest.raises(ParameterError, match=r"r_int = 0.03 m: must be smaller than r_out = 0.02 m"):
        BrakeParams(r_int=0.03, r_out=0.02)


# ---------------------------------------------------------------- design study


def test_ratio_claim_holds_only_at_fixed_pressure() -> None:
    claim = design_brake.ratio_claim(0.005, 0.02)
    assert claim.same_pressure == pytest.approx(4.65 / 2.3625, rel=1e-12), "Table 2 rows 3 / 1"
    assert 1.9 < claim.same_pressure < 2.0, "'almost twice' at the paper's fixed pressure"
    assert claim.same_force_ring == pytest.approx(claim.same_force_paper, rel=1e-12), "same shape factor"
    assert 1.2 < claim.same_force_ring < 1.25, "with the same spring the gain is only about 1.23"


def test_design_brake_prints_table_and_writes_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    design_brake.add_arguments(parser)
    png = tmp_path / "brake.png"
    assert design_brake.run(parser.parse_args(["-o", str(png)])) == 0, "all rows match the print"
    out = capsys.readouterr().out
    for row in TABLE2_PRINTED:
        assert row.torque_x100 in out, f"row {row.n} printed"
    assert "x1.968" in out and png.stat().st_size > 1000


def test_design_brake_refuses_impossible_friction_coefficient(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    design_brake.add_arguments(parser)
    assert design_brake.run(parser.parse_args(["--friction-coefficient", "-1"])) == 2
    assert "friction_coefficient = -1.0" in capsys.readouterr().err, "one line naming the parameter"


def test_design_brake_says_table2_does_not_span_the_claimed_range(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    design_brake.add_arguments(parser)
    assert design_brake.run(parser.parse_args([])) == 0
    out = capsys.readouterr().out
    low, high = design_brake.table2_range(table2_rows())
    assert (round(low, 2), round(high, 2)) == (2.27, 4.65), "Table 2 rows 4 and 3: 227.344 and 465 N m 10^-2"
    line = next(x for x in out.splitlines() if x.startswith("Range of |M_fr|"))
    assert "2.273 - 4.650 N·m" in line and "does NOT match the 2.0-4.5 N·m" in line, (
        "conclusion 2's 2.0-4.5 N m is not what its own Table 2 spans")
    assert "+13.7 %" in line and "+3.3 %" in line
