"""Two-phase stepper motor + driver physics core (paper eq. 1; sign convention of docs/architecture.md).

Model (eq. 1 with the mechanical row's sign, Km = p n Phi_m, Nr = p):

- flux linkages ``psi_a = L i_a + M i_b + (Km/Nr) cos(Nr theta)``, ``psi_b = L i_b + M i_a + (Km/Nr) sin(Nr theta)``;
  phase equations ``v = R i + d psi/dt``, i.e. back-EMF ``e_a = -Km w sin(Nr theta)``, ``e_b = +Km w cos(Nr theta)``;
- electromagnetic torque ``T = Km (-i_a sin(Nr theta) + i_b cos(Nr theta))`` (``i_a = I`` holds ``theta = 0``,
  ``i_b = I`` holds ``theta = pi/(2 Nr)``, one full step forward), optional detent ``-T_d sin(4 Nr theta)``;
- ``(J_rotor + J_load) dw/dt = T + T_detent + tau_load - D w - T_friction``, where ``tau_load`` is the external load
  torque (``motor/load``, as an ideal gear reflects it), optionally with a held-load stiffness ``-k (theta -
  theta_step_start)``, and ``T_friction`` is Coulomb friction plus the brake's holding capacity plus the gear's mesh
  friction (:mod:`transmission`: ``|tau_load| (1/eta - 1)`` against a motor driving the load, ``|tau_load| (1 -
  eta_b)`` when the load drives), applied as stick-slip friction;
- the driver's averaged current regulator feeds forward ``back_emf_compensation`` of the back-EMF
  (:func:`regulator_voltages`, :mod:`driver`).

Friction is Karnopp-style inside each sub-step: while ``|w|`` is inside a velocity band of one sub-step's friction
impulse (``F h / J``) the friction cancels the rest of the shaft torque up to its capacity in the direction that
torque pushes (stick: the rotor does not move, no creep), outside the band it slides at the capacity against the
motion; at the end of a sub-step in which the speed crossed zero or ended inside the band while the capacity holds,
``w`` is set to exactly 0 (impulse clamp) and the kinetic energy removed is booked as friction loss. No chatter: a
stuck rotor stays bit-exactly still (and a de-energised one held at rest is not integrated at all).

Numerics. The stiffest mode is the averaged current loop (time constant ``tau``, 100 us by default, see
:mod:`driver`); the open-loop electrical ``L/R`` (ms) and the magnetic spring (about 300 Hz) are slower. Each macro
step ``dt`` (1 ms) is split into ``n = ceil(dt/substep)`` equal sub-steps (``substep`` = 70 us by default, i.e.
15 sub-steps of 66.7 us; required ``<= tau`` so ``h/tau <= 1``, inside RK4's stability interval of 2.78) and
integrated with the classical fixed-step RK4 on hand-unrolled float math (plain floats and ``math``, no numpy, no
containers built per sub-step other than the stage tuples): one sub-step loop (``StepperDrive._integrate``), a
per-mode sub-step integrator (averaged loop, PWM periods, freewheeling bridge) and module-level kernels sharing
:func:`shaft_torque`, :func:`static_friction` and :func:`regulator_voltages`. The step generator runs at the
sub-step rate and the micro-step current references are held constant within each sub-step (above one micro-step
per sub-step, for 1/16 stepping of a 1.8 deg motor above about 30 rad/s, the references advance several micro-steps
at once; the current loop's lag ``tau`` smooths that out), so the continuous ODE is piecewise smooth between
sub-step boundaries; :func:`reference_trajectory` integrates exactly that ODE (:func:`rhs`) with
``solve_ivp(method="Radau", rtol=1e-10)`` segment by segment from a recorded run: with the 17HS4401 preset at
60 rad/s under a -0.05 N*m load the rotor angle stays within 1e-4 rad of it over a 200-full-step move
(``test_stepper_accuracy``). Cost: 16-32 us CPU per 1 ms macro step at 70 rad/s, the averaged loop's sub-steps
compiled with numba as one call (:func:`_averaged_substeps`, the bits of the general loop and of the interpreted
one; ``prosthesis bench --only plant``, docs/benchmarks.md); a rotor held at rest with the bridge open skips
the freewheel sub-steps, in which nothing changes (:meth:`StepperDrive._hold_open`).
``chopper = "pwm"`` integrates each PWM period in up to three constant-voltage segments (RK4 steps of at most
``substep``).

``solver = "recurrent"`` evaluates ``sin``/``cos(Nr theta)`` in the RK4 stages by the recurrent approximation of
eq. (2) about the sub-step's start angle (one exact evaluation per sub-step); the error of each evaluation is
bounded by ``(Nr d theta)^2 / 2`` (:mod:`recurrent`), :func:`compare_solvers` measures cost and error. In CPython
it saves nothing (``math.sin`` costs about as much as the arithmetic that replaces it) and differs from the
direct solution by a few 1e-5 rad; it is there to quantify the paper's method, not to speed things up.

Energy ledger (:class:`EnergyLedger`): electrical energy in + load work = copper (+ freewheel diode) loss +
viscous + Coulomb + brake + gear friction loss + change of kinetic energy + change of magnetic energy
``L(i_a^2 + i_b^2)/2 + M i_a i_b`` + change of detent potential; the power integrals use the RK4 stage weights.
"""

from __future__ import annotations

import itertools
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import numpy.typing as npt
from numba.extending import register_jitable

from prosthesis_base.config import config_dir, node_params, read_params_file
from prosthesis_base.errors import ConfigError
from prosthesis_base.params import from_mapping, param, positive, require, validate
from prosthesis_base.records import record
from prosthesis_sim.models.driver import (
    DriverParams,
    StepGenerator,
    current_references,
    microstep_angle,
    profile_step,
)
from prosthesis_sim.models.recurrent import step_error_bound
from prosthesis_sim.models.transmission import gear_friction

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class StepperParams:
    """Motor constants of eq. (1) and the gear on its shaft (ROS parameter names of the ``stepper_driver`` node).

    Torque constant convention: ``Km`` is the peak torque per ampere of the current vector, ``T = Km I sin(load
    angle)`` with ``I`` the amplitude the micro-stepping table gives each phase (``i_a = I cos phi``, ``i_b = I sin
    phi``). A datasheet's holding torque is measured with both phases at the rated current ``I_r`` (a current
    vector of ``sqrt(2) I_r``), so ``Km = T_hold / (sqrt(2) I_r)``: 0.40 N*m at 1.7 A gives 0.166 N*m/A for the
    17HS4401 (read as one phase on it would be 0.235). The same number is the back-EMF constant in V*s/rad.

    ``gear_efficiency`` / ``gear_backdrive_efficiency`` are the gear's (:mod:`transmission`), applied on the motor
    shaft as load-proportional stick-slip friction; they come from the params-file's ``/**`` section next to
    ``gear_ratio``.
    """

    rotor_inertia: float = positive(5.4e-6, "rotor moment of inertia J", "kg*m^2", 1.0)
    phase_resistance: float = positive(1.5, "phase winding resistance r", "ohm", 1e4)
    phase_inductance: float = positive(2.8e-3, "phase self-inductance L", "H", 10.0)
    mutual_inductance: float = param(0.0, "mutual inductance M between the phases", "H", -10.0, 10.0)
    torque_constant: float = positive(
        0.166, "torque constant Km = p n Phi_m, peak torque per A of the current vector (also back-EMF constant)",
        "N*m/A", 100.0)
    rotor_teeth: int = param(50, "rotor teeth Nr (= pole pairs p); full step = (pi/2)/Nr", "", 1, 1000)
    viscous_friction: float = param(1e-3, "viscous friction coefficient D", "N*m*s/rad", 0.0, 100.0)
    coulomb_friction: float = param(0.0, "Coulomb (bearing) friction torque", "N*m", 0.0, 100.0)
    detent_torque: float = param(0.0, "detent torque amplitude T_d of -T_d sin(4 Nr theta)", "N*m", 0.0, 100.0)
    load_inertia: float = param(0.0, "load inertia reflected to the motor shaft", "kg*m^2", 0.0, 100.0)
    gear_efficiency: float = param(0.729, "gear efficiency, motor driving the load", "", 0.0, 1.0, low_open=True)
    gear_backdrive_efficiency: float = param(
        0.702, "gear efficiency, load driving the motor (0 = self-locking)", "", 0.0, 1.0)

    def __post_init__(self) -> None:
        validate(self)
        require(self.gear_backdrive_efficiency <= self.gear_efficiency, "gear_backdrive_efficiency",
                self.gear_backdrive_efficiency, f"must not exceed gear_efficiency = {self.gear_efficiency:g} "
                "(the same mesh friction costs more when the load drives)")
        require(isinstance(self.rotor_teeth, int), "rotor_teeth", self.rotor_teeth, "must be an integer")
        require(abs(self.mutual_inductance) < self.phase_inductance, "mutual_inductance", self.mutual_inductance,
                f"|mutual_inductance| must be smaller than phase_inductance = {self.phase_inductance:g} H", "H")

    @property
    def full_step(self) -> float:
        """Rotor angle of one full step [rad]."""
        return 0.5 * math.pi / self.rotor_teeth

    @property
    def total_inertia(self) -> float:
        """Rotor plus reflected load inertia [kg*m^2]."""
        return self.rotor_inertia + self.load_inertia


@record
class MotorState:
    """Motor and driver state at the end of a macro step (SI units, angles in rad)."""

    time: float  #: simulation time since construction [s]
    theta: float  #: rotor angle [rad], positive = closing
    omega: float  #: rotor speed [rad/s]
    i_a: float  #: phase A current [A]
    i_b: float  #: phase B current [A]
    v_a: float  #: phase A terminal voltage [V] (averaged over the PWM period)
    v_b: float  #: phase B terminal voltage [V]
    e_a: float  #: phase A back-EMF [V]
    e_b: float  #: phase B back-EMF [V]
    torque: float  #: electromagnetic torque [N*m] (without detent)
    i_ref_a: float  #: phase A current reference [A]
    i_ref_b: float  #: phase B current reference [A]
    commanded_angle: float  #: micro-step-quantised commanded rotor angle [rad]
    load_angle: float  #: rotor minus command, electrical [rad], wrapped to [-pi, pi); negative = lagging
    lost_steps: int  #: full steps the rotor has slipped from the command (4 per electrical turn)
    enabled: bool  #: coils energised
    stuck: bool  #: friction (Coulomb + brake + gear) holds the rotor at rest
    friction_torque: float  #: Coulomb + brake + gear friction torque on the shaft at the end of the step [N*m]


@dataclass(frozen=True)
class EnergyLedger:
    """Energy bookkeeping since construction [J] (eq. 1 power balance)."""

    electrical_in: float
    copper: float
    viscous: float
    coulomb: float
    brake: float
    gear: float  #: gear mesh friction loss
    load_work: float
    kinetic: float
    magnetic: float
    detent: float
    kinetic0: float
    magnetic0: float
    detent0: float

    @property
    def friction(self) -> float:
        """Viscous + Coulomb + brake + gear loss [J]."""
        return self.viscous + self.coulomb + self.brake + self.gear

    @property
    def electromechanical_work(self) -> float:
        """Work the magnet did on the rotor, ``int T_em omega dt`` [J], from the mechanical side of the balance:
        kinetic and detent energy gained plus friction minus the load's work. The electrical side converts the
        same energy, ``int (e_a i_a + e_b i_b) dt``, only with the back-EMF sign of :mod:`stepper`."""
        return ((self.kinetic - self.kinetic0) + (self.detent - self.detent0) + self.friction - self.load_work)

    @property
    def residual(self) -> float:
        """Energy in minus energy accounted for [J]: zero up to integration error."""
        stored = (self.kinetic - self.kinetic0) + (self.magnetic - self.magnetic0) + (self.detent - self.detent0)
        return self.electrical_in + self.load_work - self.copper - self.friction - stored


def electromagnetic_torque(motor: StepperParams, i_a: float, i_b: float, theta: float) -> float:
    """``T = Km (-i_a sin(Nr theta) + i_b cos(Nr theta))`` [N*m] (eq. 1, mechanical row)."""
    x = motor.rotor_teeth * theta
    return motor.torque_constant * (-i_a * math.sin(x) + i_b * math.cos(x))


def holding_torque(motor: StepperParams, current: float, load_angle: float) -> float:
    """Restoring torque at electrical load angle ``load_angle`` [rad]: ``-Km I sin(load_angle)`` (eq. 1 with the
    current vector ``load_angle`` ahead of the rotor; the design studies' static torque)."""
    return -motor.torque_constant * current * math.sin(load_angle)


def voltage_limited_current(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """Largest phase current amplitude the supply can force at rotor speed ``omega`` [A].

    Solves ``V = sqrt((I R + V_bemf)^2 + (2 pi f L I)^2)`` with ``V_bemf = Km |omega|`` and electrical
    frequency ``2 pi f = Nr |omega|`` (f = step rate / 4), then clamps to ``current_limit``.
    """
    w = abs(omega)
    r = motor.phase_resistance
    x = motor.rotor_teeth * w * motor.phase_inductance
    e = motor.torque_constant * w
    v = driver.supply_voltage
    if e >= v:
        return 0.0
    a = r * r + x * x
    i = (-r * e + math.sqrt(r * r * e * e - a * (e * e - v * v))) / a
    return min(i, driver.current_limit)


# ------------------------------------------------------------------ the current loop at constant speed (analytic)
#: root-finding steps (and bracket width) of the clamp's describing-function gain; golden-section steps of the
#: pull-out load angle (bracket 1e-5 rad: the torque is flat at its maximum)
_GAIN_ITERATIONS = 60
_GAIN_TOLERANCE = 1e-12
_ANGLE_ITERATIONS = 26
_OPERATING_ITERATIONS = 40  #: bisection steps of the operating load angle (pi / 2^40)
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


def clamp_gain(amplitude: float, limit: float) -> float:
    """Describing function of the supply clamp: the fundamental of a sinusoid of ``amplitude`` clipped to
    ``+-limit``, over ``amplitude`` (1 unclipped; tends to ``4 limit / (pi amplitude)`` for a square wave)."""
    if amplitude <= limit:
        return 1.0
    r = limit / amplitude
    return (2.0 / math.pi) * (math.asin(r) + r * math.sqrt(1.0 - r * r))


class _Loop:
    """The averaged current loop at one constant rotor speed (:func:`regulated_current`), constants precomputed."""

    def __init__(self, motor: StepperParams, driver: DriverParams, omega: float) -> None:
        tau = driver.current_loop_time_constant
        self.r, self.l_tau = motor.phase_resistance, motor.phase_inductance / tau
        self.gain_r = self.r + self.l_tau
        self.reactance = motor.rotor_teeth * abs(omega) * motor.phase_inductance
        self.c = driver.back_emf_compensation
        self.emf = 1j * motor.torque_constant * abs(omega)
        self.current, self.supply, self.dc = driver.current_limit, driver.supply_voltage, omega == 0.0

    def phasors(self, load_angle: float, gain: float) -> tuple[complex, complex]:
        """Steady current and raw regulator voltage when the clamp passes ``gain`` of the fundamental."""
        i_ref = self.current * complex(math.cos(load_angle), -math.sin(load_angle))
        i = (gain * self.gain_r * i_ref + (gain * self.c - 1.0) * self.emf) / complex(
            self.r + gain * self.l_tau, self.reactance)
        return i, self.gain_r * i_ref - self.l_tau * i + self.c * self.emf

    def saturates(self, load_angle: float) -> bool:
        return abs(self.phasors(load_angle, 1.0)[1]) > self.supply

    def settle(self, load_angle: float) -> complex:
        """The current phasor with the clamp's gain consistent with the regulator voltage."""
        i, v = self.phasors(load_angle, 1.0)
        vs = self.supply
        if abs(v) <= vs:
            return i
        if self.dc:  # direct currents, v = R i: the clamp scales them (no wave to clip)
            return i * (vs / abs(v))

        def excess(gain: float) -> float:  # falls from > 0 at gain 0 through zero to < 0 at gain 1
            return clamp_gain(abs(self.phasors(load_angle, gain)[1]), vs) - gain

        lo, hi, f_lo, f_hi = 0.0, 1.0, excess(0.0), excess(1.0)
        mid, side = 1.0, 0
        for _ in range(_GAIN_ITERATIONS):  # regula falsi, Illinois variant
            mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
            f_mid = excess(mid)
            if f_mid == 0.0 or hi - lo < _GAIN_TOLERANCE:
                break
            if f_mid > 0.0:
                lo, f_lo = mid, f_mid
                f_hi = 0.5 * f_hi if side == 1 else f_hi
                side = 1
            else:
                hi, f_hi = mid, f_mid
                f_lo = 0.5 * f_lo if side == -1 else f_lo
                side = -1
        return self.phasors(load_angle, mid)[0]

    def unclamped_pullout_angle(self) -> float:
        return -0.5 * math.pi - math.atan2(self.reactance, self.gain_r)

    def pullout_angle(self) -> float:
        unclamped = self.unclamped_pullout_angle()
        if not self.saturates(unclamped):
            return unclamped
        lo, hi = -math.pi, 0.0
        a, b = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
        fa, fb = self.settle(a).imag, self.settle(b).imag
        for _ in range(_ANGLE_ITERATIONS):
            if fa > fb:
                hi, b, fb = b, a, fa
                a = hi - _GOLDEN * (hi - lo)
                fa = self.settle(a).imag
            else:
                lo, a, fa = a, b, fb
                b = lo + _GOLDEN * (hi - lo)
                fb = self.settle(b).imag
        return 0.5 * (lo + hi)


def operating_current(motor: StepperParams, driver: DriverParams, omega: float, torque: float) -> complex:
    """The current loop's phasor (:func:`regulated_current`) where the rotor settles at speed ``omega`` to make the
    mean electromagnetic torque ``torque`` [N*m]: on the stable branch, between :func:`pullout_load_angle` and the
    load angle half a turn after it, where ``Km Im(i)`` falls monotonically (bisection). A torque beyond the
    pull-out torque gives the pull-out phasor."""
    loop = _Loop(motor, driver, omega)
    lo = loop.pullout_angle()
    hi = lo + math.pi
    wanted = torque / motor.torque_constant
    if loop.settle(lo).imag <= wanted:
        return loop.settle(lo)
    for _ in range(_OPERATING_ITERATIONS):
        mid = 0.5 * (lo + hi)
        if loop.settle(mid).imag > wanted:
            lo = mid
        else:
            hi = mid
    return loop.settle(0.5 * (lo + hi))


def regulated_current(motor: StepperParams, driver: DriverParams, omega: float, load_angle: float) -> complex:
    """Phase-current phasor [A] the averaged current loop (:func:`regulator_voltages`) settles to while the
    command turns at constant rotor speed ``omega`` with the rotor at electrical ``load_angle`` from it.

    Rotor frame: real part along the magnet's flux (d axis), imaginary part along the torque axis (q axis), so
    the mean electromagnetic torque is ``Km Im(i)`` and ``|i|`` the phase-current amplitude. With back-EMF
    ``E = j Km omega``, reference ``I e^(-j load_angle)`` and feed-forward fraction ``c``, the regulator
    ``v = (R + L/tau) i_ref - (L/tau) i + c E`` drives the phase ``v = (R + j Nr omega L) i + E``; the supply
    clamps each phase at ``+-V``, which passes the fraction :func:`clamp_gain` of the fundamental (harmonics
    neglected). So ``i = (k (R + L/tau) i_ref + (k c - 1) E) / (R + k L/tau + j Nr omega L)`` with ``k`` the
    clamp's gain at the resulting regulator voltage (regula falsi). Unclamped (``k = 1``) the loop lags its
    reference by ``atan(Nr omega L / (R + L/tau))`` and loses ``(1 - c) E / (R + L/tau + j Nr omega L)`` to the
    back-EMF (the electrical damping of :mod:`linear`); the mutual inductance is neglected (zero for both presets).
    """
    return _Loop(motor, driver, omega).settle(load_angle)


def regulator_saturates(motor: StepperParams, driver: DriverParams, omega: float, load_angle: float) -> bool:
    """Whether the regulator's voltage at this operating point exceeds the supply (the clamp cuts in)."""
    return _Loop(motor, driver, omega).saturates(load_angle)


def pullout_load_angle(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """Electrical load angle [rad] at which the current loop's torque ``Km Im(i)`` (:func:`regulated_current`)
    is largest at rotor speed ``omega``: past it the rotor falls out of step.

    Unclamped it is ``-pi/2 - atan(Nr omega L / (R + L/tau))``, the reference leading by the loop's lag; clamped it
    is found by golden-section search over ``[-pi, 0]`` (the torque is unimodal there).
    """
    return _Loop(motor, driver, omega).pullout_angle()


def pullout_current(motor: StepperParams, driver: DriverParams, omega: float) -> float:
    """Torque-axis current at pull-out [A]: ``Im(i)`` of :func:`regulated_current` at :func:`pullout_load_angle`,
    so that ``Km`` times it is the largest mean electromagnetic torque the motor makes at speed ``omega`` (at
    standstill ``min(I, V/R)``). Not negative: 0 where the back-EMF leaves the loop no torque at all."""
    loop = _Loop(motor, driver, omega)
    return max(0.0, loop.settle(loop.pullout_angle()).imag)


# ------------------------------------------------------- the same current loop on arrays (design sweeps)
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def clamp_gain_array(amplitude: FloatArray, limit: FloatArray) -> FloatArray:
    """:func:`clamp_gain` element by element."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _clamp_gains(amplitude, limit)


def _clamp_gains(amplitude: FloatArray, limit: FloatArray) -> FloatArray:
    r = np.minimum(limit / amplitude, 1.0)
    out: FloatArray = np.where(amplitude <= limit, 1.0, (2.0 / math.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r)))
    return out


@dataclass(frozen=True)
class _LoopArrays:
    """:class:`_Loop` for many operating points at once (flat arrays): the same equations
    (:func:`regulated_current`) and the same root-finding steps, so the results equal the scalar functions' to
    rounding. Early exits become masks: a point whose regula falsi has converged is frozen (``np.where``) while
    the others go on, and the loop ends once every point is frozen, which gives what running the full iteration
    count would."""

    r: float
    l_tau: float
    gain_r: float
    impedance: npt.NDArray[np.complex128]  #: R + j Nr |omega| L [ohm]
    emf: npt.NDArray[np.complex128]  #: back-EMF phasor j Km |omega| [V]
    c_emf: npt.NDArray[np.complex128]  #: its fed-forward part c E [V]
    current: FloatArray  #: current_limit [A]
    supply: FloatArray  #: supply_voltage [V]
    dc: BoolArray  #: omega == 0

    @classmethod
    def of(cls, motor: StepperParams, driver: DriverParams, omega: Any, current: Any, supply: Any) -> _LoopArrays:
        tau = driver.current_loop_time_constant
        w, current, supply = (np.ravel(x).astype(float) for x in np.broadcast_arrays(omega, current, supply))
        speed = np.abs(w)
        r, l_tau = motor.phase_resistance, motor.phase_inductance / tau
        emf = 1j * (motor.torque_constant * speed)
        return cls(r, l_tau, r + l_tau, r + 1j * (motor.rotor_teeth * speed * motor.phase_inductance), emf,
                   driver.back_emf_compensation * emf, current, supply, w == 0.0)

    def take(self, index: npt.NDArray[np.intp]) -> _LoopArrays:
        return _LoopArrays(self.r, self.l_tau, self.gain_r, self.impedance[index], self.emf[index],
                           self.c_emf[index], self.current[index], self.supply[index], self.dc[index])

    def drive(self, load_angle: FloatArray) -> npt.NDArray[np.complex128]:
        """The regulator's voltage before the loop's feedback, ``(R + L/tau) i_ref + c E`` [V]."""
        out: npt.NDArray[np.complex128] = self.gain_r * self.current * np.exp(-1j * load_angle) + self.c_emf
        return out

    def current_at(self, drive: npt.NDArray[np.complex128], gain: FloatArray | float) -> npt.NDArray[np.complex128]:
        """``i = (k (R + L/tau) i_ref + (k c - 1) E) / (R + k L/tau + j Nr omega L)`` with the clamp's gain ``k``."""
        out: npt.NDArray[np.complex128] = (gain * drive - self.emf) / (gain * self.l_tau + self.impedance)
        return out

    def settle(self, load_angle: FloatArray) -> FloatArray:
        """``Im`` of :meth:`_Loop.settle`: the torque-axis current with the clamp's gain consistent with the
        regulator voltage."""
        return self.settle_phasor(load_angle).imag

    def settle_phasor(self, load_angle: FloatArray) -> npt.NDArray[np.complex128]:
        """:meth:`_Loop.settle`."""
        drive = self.drive(load_angle)
        i = self.current_at(drive, 1.0)
        v = np.abs(drive - self.l_tau * i)
        over = v > self.supply
        direct = np.flatnonzero(over & self.dc)  # direct currents, v = R i: the clamp scales them
        i[direct] *= self.supply[direct] / v[direct]
        clipped = np.flatnonzero(over & ~self.dc)
        if clipped.size:
            sub, sub_drive = self.take(clipped), drive[clipped]
            i[clipped] = sub.current_at(sub_drive, sub.gain(sub_drive, v[clipped]))
        return i

    def gain(self, drive: npt.NDArray[np.complex128], unclamped: FloatArray) -> FloatArray:
        """The clamp's gain consistent with the regulator voltage (:meth:`_Loop.settle`'s Illinois regula falsi),
        ``unclamped`` the voltage's modulus at gain 1."""

        def excess(gain: FloatArray | float) -> FloatArray:
            return _clamp_gains(np.abs(drive - self.l_tau * self.current_at(drive, gain)), self.supply) - gain

        shape = drive.shape
        lo, hi, f_lo, f_hi = np.zeros(shape), np.ones(shape), excess(0.0), _clamp_gains(unclamped, self.supply) - 1.0
        mid, last_up, last_down = np.ones(shape), np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
        active = np.ones(shape, dtype=bool)
        for _ in range(_GAIN_ITERATIONS):
            mid = np.where(active, (lo * f_hi - hi * f_lo) / (f_hi - f_lo), mid)
            f_mid = excess(mid)
            active &= (f_mid != 0.0) & (hi - lo >= _GAIN_TOLERANCE)
            if not active.any():
                break
            up = active & (f_mid > 0.0)
            down = active & ~up
            lo, hi = np.where(up, mid, lo), np.where(down, mid, hi)
            f_hi = np.where(down, f_mid, f_hi * np.where(up & last_up, 0.5, 1.0))
            f_lo = np.where(up, f_mid, f_lo * np.where(down & last_down, 0.5, 1.0))
            last_up, last_down = up, down  # a frozen point stays frozen
        return mid

    def pullout_angle(self) -> FloatArray:
        """:meth:`_Loop.pullout_angle`: the unclamped angle, or the golden-section search where it saturates."""
        angle: FloatArray = -0.5 * math.pi - np.arctan2(self.impedance.imag, self.gain_r)
        drive = self.drive(angle)
        clamped = np.flatnonzero(np.abs(drive - self.l_tau * self.current_at(drive, 1.0)) > self.supply)
        if clamped.size:
            angle[clamped] = self.take(clamped).golden_section()
        return angle

    def golden_section(self) -> FloatArray:
        shape = self.supply.shape
        lo, hi = np.full(shape, -math.pi), np.zeros(shape)
        a, b = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
        fa, fb = self.settle(a), self.settle(b)
        for _ in range(_ANGLE_ITERATIONS):
            left = fa > fb
            hi, lo = np.where(left, b, hi), np.where(left, lo, a)
            probe = np.where(left, hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo))
            f_probe = self.settle(probe)
            a, b = np.where(left, probe, b), np.where(left, a, probe)
            fa, fb = np.where(left, f_probe, fb), np.where(left, fa, f_probe)
        out: FloatArray = 0.5 * (lo + hi)
        return out


def _loop_arrays(motor: StepperParams, driver: DriverParams, omega: Any, current_limit: Any, supply_voltage: Any,
                 *more: Any) -> tuple[_LoopArrays, tuple[int, ...], list[FloatArray]]:
    """The flat loop of the broadcast inputs (None: the driver's current limit and supply), their broadcast shape
    and the further inputs ``more`` broadcast and flattened alike (None stays None)."""
    current = driver.current_limit if current_limit is None else current_limit
    supply = driver.supply_voltage if supply_voltage is None else supply_voltage
    given = [x for x in more if x is not None]
    shape = np.broadcast_shapes(*(np.shape(x) for x in (omega, current, supply, *given)))
    flat = [np.ravel(np.broadcast_to(np.asarray(x, dtype=float), shape)) for x in (omega, current, supply, *given)]
    extras = iter(flat[3:])
    return (_LoopArrays.of(motor, driver, flat[0], flat[1], flat[2]), shape,
            [next(extras) if x is not None else None for x in more])  # type: ignore[misc]


def pullout_load_angle_array(motor: StepperParams, driver: DriverParams, omega: Any, current_limit: Any = None,
                             supply_voltage: Any = None) -> FloatArray:
    """:func:`pullout_load_angle` on broadcast arrays of rotor speed, current limit and supply voltage (None: the
    driver's): the unclamped ``-pi/2 - atan(Nr omega L / (R + L/tau))``, or the same golden-section search where
    the clamp cuts in (:class:`_LoopArrays`)."""
    loop, shape, _ = _loop_arrays(motor, driver, omega, current_limit, supply_voltage)
    with np.errstate(divide="ignore", invalid="ignore"):  # frozen points of the regula falsi
        out: FloatArray = loop.pullout_angle().reshape(shape)
    return out


def pullout_current_array(motor: StepperParams, driver: DriverParams, omega: Any, current_limit: Any = None,
                          supply_voltage: Any = None, pullout_angle: Any = None) -> FloatArray:
    """:func:`pullout_current` on broadcast arrays of rotor speed, current limit and supply voltage (None: the
    driver's): ``Im(i)`` of :func:`regulated_current` at :func:`pullout_load_angle`, not negative. The same
    equations and iterations (:class:`_LoopArrays`), equal to the scalar function to rounding
    (``test/test_pullout.py``). ``pullout_angle``: :func:`pullout_load_angle_array` of the same points, if known."""
    loop, shape, (angle,) = _loop_arrays(motor, driver, omega, current_limit, supply_voltage, pullout_angle)
    with np.errstate(divide="ignore", invalid="ignore"):  # frozen points of the regula falsi
        out: FloatArray = np.maximum(0.0, loop.settle(loop.pullout_angle() if angle is None else angle))
    return out.reshape(shape)


def operating_current_array(motor: StepperParams, driver: DriverParams, omega: Any, torque: Any,
                            current_limit: Any = None, supply_voltage: Any = None, pullout_angle: Any = None,
                            ) -> npt.NDArray[np.complex128]:
    """:func:`operating_current` on broadcast arrays (speed, torque, current limit, supply voltage; None: the
    driver's): the loop's phasor on the stable branch where ``Km Im(i)`` is ``torque`` (bisection between the
    pull-out angle and half a turn after it), the pull-out phasor beyond the pull-out torque. Equal to the scalar
    function to rounding (``test/test_pullout.py``). ``pullout_angle``: :func:`pullout_load_angle_array` of the
    same points, if known."""
    loop, shape, (wanted, angle) = _loop_arrays(motor, driver, omega, current_limit, supply_voltage, torque,
                                                pullout_angle)
    with np.errstate(divide="ignore", invalid="ignore"):  # frozen points of the regula falsi
        lo = loop.pullout_angle() if angle is None else angle
        return _operating_phasor(loop, wanted / motor.torque_constant, lo).reshape(shape)


def _operating_phasor(loop: _LoopArrays, wanted: FloatArray, lo: FloatArray) -> npt.NDArray[np.complex128]:
    """:func:`operating_current_array` on the flat loop, ``wanted`` the torque-axis current [A], ``lo`` the
    pull-out angle."""
    i = loop.settle_phasor(lo)
    search = np.flatnonzero(~(i.imag <= wanted))
    if search.size:
        sub, goal = loop.take(search), wanted[search]
        low = lo[search]
        high = low + math.pi
        for _ in range(_OPERATING_ITERATIONS):
            mid = 0.5 * (low + high)
            above = sub.settle(mid) > goal
            low, high = np.where(above, mid, low), np.where(above, high, mid)
        i[search] = sub.settle_phasor(0.5 * (low + high))
    return i


def shaft_torque(km: float, td: float, i_a: float, i_b: float, s: float, c: float, load: float) -> float:
    """Torque on the shaft before viscous and friction terms [N*m] (eq. 1, mechanical row, plus detent and load).

    ``Km (i_b cos x - i_a sin x) - T_d sin(4 x) + load`` with ``s = sin x``, ``c = cos x``, ``x = Nr theta`` and
    ``sin 4x = 4 s c (c^2 - s^2)``: :func:`electromagnetic_torque` plus the detent, from the sine and cosine the
    integrator already has. The one copy every kernel uses.
    """
    return km * (i_b * c - i_a * s) - 4.0 * td * s * c * (c * c - s * s) + load


def static_friction(torque: float, cap_up: float, cap_down: float) -> float:
    """Friction torque [N*m] holding a shaft at rest: it cancels the rest of the shaft torque ``torque`` up to the
    capacity ``cap_up`` against motion in ``+theta`` or ``cap_down`` in ``-theta`` (Karnopp's stick band; outside
    the band the friction slides at ``-cap_up`` or ``+cap_down``)."""
    if torque > cap_up:
        return -cap_up
    if torque < -cap_down:
        return cap_down
    return -torque


_shaft_torque = numba.njit(cache=True)(shaft_torque)
_static_friction = numba.njit(cache=True)(static_friction)


def regulator_voltages(r: float, l_tau: float, m_tau: float, compensation: float, i_ref_a: float,
                       i_ref_b: float, i_a: float, i_b: float, e_a: float, e_b: float) -> tuple[float, float]:
    """The averaged current regulator's phase voltages before the supply clamp [V] (see :mod:`driver`).

    ``v = R i_ref + (L/tau)(i_ref - i) + (M/tau)(i_ref' - i') + c e`` with ``c`` = ``back_emf_compensation``.
    """
    v_a = r * i_ref_a + l_tau * (i_ref_a - i_a) + m_tau * (i_ref_b - i_b) + compensation * e_a
    v_b = r * i_ref_b + l_tau * (i_ref_b - i_b) + m_tau * (i_ref_a - i_a) + compensation * e_b
    return v_a, v_b


def _clamp(v: float, limit: float) -> float:
    return limit if v > limit else (-limit if v < -limit else v)


def _loop_voltages(motor: StepperParams, driver: DriverParams, i_ref_a: float, i_ref_b: float,
                   i_a: float, i_b: float, e_a: float, e_b: float) -> tuple[float, float]:
    """:func:`regulator_voltages` clamped to the supply."""
    tau = driver.current_loop_time_constant
    va, vb = regulator_voltages(motor.phase_resistance, motor.phase_inductance / tau, motor.mutual_inductance / tau,
                                driver.back_emf_compensation, i_ref_a, i_ref_b, i_a, i_b, e_a, e_b)
    return _clamp(va, driver.supply_voltage), _clamp(vb, driver.supply_voltage)


def rhs(t: float, y: Sequence[float], motor: StepperParams, driver: DriverParams, i_ref_a: float,
        i_ref_b: float, load_torque: float = 0.0, load_stiffness: float = 0.0, theta_start: float = 0.0,
        ) -> list[float]:
    """Right-hand side of eq. (1) with the averaged current loop, for ``scipy.integrate.solve_ivp``.

    ``y = [i_a, i_b, theta, omega]``; the current references are constant (one segment). Coulomb and gear friction
    slide only (``-sign(omega)`` times their capacity, the gear's from ``load_torque``: use it for references without
    sticking); no brake.
    """
    del t
    i_a, i_b, theta, omega = y[0], y[1], y[2], y[3]
    km, nr = motor.torque_constant, motor.rotor_teeth
    s, c = math.sin(nr * theta), math.cos(nr * theta)
    e_a, e_b = -km * omega * s, km * omega * c
    v_a, v_b = _loop_voltages(motor, driver, i_ref_a, i_ref_b, i_a, i_b, e_a, e_b)
    r, ell, m = motor.phase_resistance, motor.phase_inductance, motor.mutual_inductance
    ua, ub = v_a - r * i_a - e_a, v_b - r * i_b - e_b
    det = ell * ell - m * m
    load = load_torque - load_stiffness * (theta - theta_start)
    torque = shaft_torque(km, motor.detent_torque, i_a, i_b, s, c, load) - motor.viscous_friction * omega
    gear_up, gear_down = gear_friction(load_torque, motor.gear_efficiency, motor.gear_backdrive_efficiency)
    if omega > 0.0:
        torque -= motor.coulomb_friction + gear_up
    elif omega < 0.0:
        torque += motor.coulomb_friction + gear_down
    return [(ell * ua - m * ub) / det, (ell * ub - m * ua) / det, omega, torque / motor.total_inertia]


def jacobian(t: float, y: Sequence[float], motor: StepperParams, driver: DriverParams, i_ref_a: float,
             i_ref_b: float, load_torque: float = 0.0, load_stiffness: float = 0.0, theta_start: float = 0.0,
             ) -> list[list[float]]:
    """Jacobian of :func:`rhs` with respect to ``y`` (for the implicit reference solvers)."""
    del t, load_torque, theta_start
    i_a, i_b, theta, omega = y[0], y[1], y[2], y[3]
    km, nr = motor.torque_constant, motor.rotor_teeth
    x = nr * theta
    s, c = math.sin(x), math.cos(x)
    e_a, e_b = -km * omega * s, km * omega * c
    de_a = (-km * omega * nr * c, -km * s)  # d e_a / d(theta, omega)
    de_b = (-km * omega * nr * s, km * c)
    tau, comp = driver.current_loop_time_constant, driver.back_emf_compensation
    r, ell, m, vs = motor.phase_resistance, motor.phase_inductance, motor.mutual_inductance, driver.supply_voltage
    va, vb = regulator_voltages(r, ell / tau, m / tau, comp, i_ref_a, i_ref_b, i_a, i_b, e_a, e_b)
    free_a, free_b = float(abs(va) < vs), float(abs(vb) < vs)
    # d u / d(i_a, i_b, theta, omega), u = v - R i - e
    fa, fb = free_a * comp - 1.0, free_b * comp - 1.0
    dua = [-free_a * ell / tau - r, -free_a * m / tau, fa * de_a[0], fa * de_a[1]]
    dub = [-free_b * m / tau, -free_b * ell / tau - r, fb * de_b[0], fb * de_b[1]]
    det = ell * ell - m * m
    row_a = [(ell * a - m * b) / det for a, b in zip(dua, dub, strict=True)]
    row_b = [(ell * b - m * a) / det for a, b in zip(dua, dub, strict=True)]
    inv_j = 1.0 / motor.total_inertia
    dtorque_dtheta = (km * nr * (-i_a * c - i_b * s) - 4.0 * nr * motor.detent_torque * math.cos(4.0 * x)
                      - load_stiffness)
    row_w = [-km * s * inv_j, km * c * inv_j, dtorque_dtheta * inv_j, -motor.viscous_friction * inv_j]
    return [row_a, row_b, [0.0, 0.0, 0.0, 1.0], row_w]


@dataclass(frozen=True)
class Segment:
    """One interval of constant inputs of a recorded run (what :func:`reference_trajectory` integrates)."""

    t0: float
    t1: float
    i_ref_a: float
    i_ref_b: float
    load_torque: float
    load_stiffness: float
    theta_start: float


class StepperDrive:
    """Stepper motor + driver: ``command`` / ``set_enabled`` / ``advance(dt, ...)`` (eq. 1).

    The coils start energised with their currents settled at the references of the micro-step nearest to
    ``theta0`` (the rotor held where it is). ``record=True`` keeps the constant-input segments of every
    sub-step in ``segments`` for :func:`reference_trajectory` (averaged chopper, no brake, no Coulomb).
    """

    def __init__(self, motor: StepperParams, driver: DriverParams, theta0: float = 0.0,
                 record: bool = False) -> None:
        self.motor = motor
        self.driver = driver
        self._coef_of = (motor, driver)
        self._coef = _Coefficients.of(motor, driver)
        self._theta_micro = microstep_angle(motor.rotor_teeth, driver.microsteps)
        self._gen = StepGenerator(driver.max_speed, driver.max_acceleration, theta0)
        self._k = round(theta0 / self._theta_micro)
        self._set_table(driver)
        self._ira, self._irb = self._table[self._k % len(self._table)]
        self._t = 0.0
        self._ia, self._ib = self._ira, self._irb
        self._th, self._om = float(theta0), 0.0
        self._enabled = True
        self._open_a = self._open_b = False
        self._sign_a = self._sign_b = 1.0
        self._stuck = False
        self._friction = 0.0
        self._va = self._vb = 0.0
        self._e_in = self._e_cu = self._e_visc = self._e_coul = self._e_brake = self._e_gear = self._e_load = 0.0
        self._kin0 = 0.0
        self._mag0 = self._magnetic()
        self._det0 = self._detent_energy()
        self.record = record
        self.segments: list[Segment] = []
        #: largest a-priori error bound (Nr d theta)^2/2 of a recurrent sin/cos evaluation seen (solver=recurrent)
        self.recurrent_error_bound = 0.0
        self.state = self._make_state()

    def retune(self, motor: StepperParams, driver: DriverParams) -> None:
        """Take new parameters between two steps, keeping the dynamic state: rotor angle and speed, phase
        currents, step generator (position, speed, target), enable and bridge state, lost steps, energy ledger.

        The micro-step index follows the step generator's position at the new resolution. A parameter that
        changes the stored energy at fixed state (inductance, inertia, detent) moves the ledger's reference
        values by the same amount: no power flowed, so the residual stays what it was.
        """
        stored_before = self.energy
        self.motor, self.driver = motor, driver
        self._coef_of, self._coef = (motor, driver), _Coefficients.of(motor, driver)
        self._theta_micro = microstep_angle(motor.rotor_teeth, driver.microsteps)
        gen = self._gen
        gen.max_speed, gen.max_acceleration = driver.max_speed, driver.max_acceleration
        gen.speed_limit = min(gen.speed_limit, driver.max_speed)
        self._set_table(driver)
        self._k = round(gen.position / self._theta_micro)
        self._ira, self._irb = self._table[self._k % len(self._table)]
        stored_after = self.energy
        self._kin0 += stored_after.kinetic - stored_before.kinetic
        self._mag0 += stored_after.magnetic - stored_before.magnetic
        self._det0 += stored_after.detent - stored_before.detent
        self.state = self._make_state()

    def _set_table(self, driver: DriverParams) -> None:
        """The micro-step current references: float pairs for the Python loops, an array for the compiled one."""
        self._table = _reference_table(driver)
        self._table_array = np.array(self._table, dtype=np.float64)

    # ----------------------------------------------------------------------------------------------- commands
    def command(self, target_angle: float, speed_limit: float | None = None) -> bool:
        """Target rotor angle [rad] and optional speed limit [rad/s] (clamped to ``max_speed``).

        Non-finite values are ignored; returns whether the command was accepted.
        """
        return self._gen.command(target_angle, speed_limit)

    def set_enabled(self, on: bool) -> None:
        """Energise (True) or de-energise (False) the coils; disabled coils carry no current."""
        on = bool(on)
        if on and not self._enabled:
            self._open_a = self._open_b = False
        elif not on and self._enabled:
            # the bridge opens: a phase at zero current stays open, the others freewheel against the supply
            self._open_a, self._open_b = self._ia == 0.0, self._ib == 0.0
            self._sign_a = 1.0 if self._ia > 0.0 else -1.0
            self._sign_b = 1.0 if self._ib > 0.0 else -1.0
        self._enabled = on

    @property
    def enabled(self) -> bool:
        return self._enabled

    @property
    def energy(self) -> EnergyLedger:
        return EnergyLedger(self._e_in, self._e_cu, self._e_visc, self._e_coul, self._e_brake, self._e_gear,
                            self._e_load, 0.5 * self.motor.total_inertia * self._om * self._om, self._magnetic(),
                            self._detent_energy(), self._kin0, self._mag0, self._det0)

    def _magnetic(self) -> float:
        m = self.motor
        return 0.5 * m.phase_inductance * (self._ia ** 2 + self._ib ** 2) + m.mutual_inductance * self._ia * self._ib

    def _detent_energy(self) -> float:
        m = self.motor
        return -m.detent_torque / (4.0 * m.rotor_teeth) * math.cos(4.0 * m.rotor_teeth * self._th)

    # ------------------------------------------------------------------------------------------------ advance
    def advance(self, dt: float, load_torque: float, brake_torque: float = 0.0,
                load_stiffness: float = 0.0) -> MotorState:
        """Integrate exactly ``dt`` [s] in equal sub-steps and return the new :class:`MotorState`.

        ``load_torque`` [N*m] acts on the shaft in the sense of theta (as an ideal gear reflects it; the gear's
        mesh friction is added here), ``brake_torque`` >= 0 [N*m] is the brake's holding capacity (stick-slip
        friction), ``load_stiffness`` [N*m/rad] makes the load ``load_torque - load_stiffness*(theta -
        theta_at_step_start)`` within the step.
        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} s: must be a finite positive time step")
        if not (math.isfinite(load_torque) and math.isfinite(load_stiffness)):
            raise ValueError(f"load_torque = {load_torque} N*m, load_stiffness = {load_stiffness} N*m/rad: "
                             "must be finite")
        if not (math.isfinite(brake_torque) and brake_torque >= 0.0):
            raise ValueError(f"brake_torque = {brake_torque} N*m: the brake's holding capacity must be >= 0")
        drv = self.driver
        if drv.chopper == "pwm" and self._enabled:
            n = max(1, math.ceil(dt * drv.pwm_frequency - 1e-9))
        else:
            n = max(1, math.ceil(dt / drv.substep - 1e-9))
        h = dt / n
        if self._coef_of[0] is not self.motor or self._coef_of[1] is not drv:  # parameters replaced in place
            self._coef_of, self._coef = (self.motor, drv), _Coefficients.of(self.motor, drv)
        shaft = _Shaft(self.motor, h, load_torque, load_stiffness, self._th, brake_torque)
        anchor = _Anchor() if drv.solver == "recurrent" else None
        if not self._enabled and self._held_open(shaft):
            self._hold_open(n, h, shaft)
            self._va, self._vb = self._back_emf()  # both phases open: the back-EMF (zero at rest)
        elif not self._enabled:
            self._integrate(n, h, shaft, anchor, *self._freewheel(shaft, anchor))
            ea, eb = self._back_emf()
            self._va = ea if self._open_a else -self._coef.vs * self._sign_a
            self._vb = eb if self._open_b else -self._coef.vs * self._sign_b
        elif drv.chopper == "pwm":
            self._integrate(n, h, shaft, anchor, *self._pwm(shaft, anchor))
        elif anchor is None and not self.record:
            self._integrate_averaged(n, h, shaft)
            self._va, self._vb = self._regulated_voltages(self._ira, self._irb, self._ia, self._ib, self._th, self._om)
        else:
            self._integrate(n, h, shaft, anchor, *self._averaged(shaft, anchor))
            self._va, self._vb = self._regulated_voltages(self._ira, self._irb, self._ia, self._ib, self._th, self._om)
        self.state = self._make_state()
        return self.state

    def _integrate(self, n: int, h: float, shaft: _Shaft, anchor: _Anchor | None, rates: Any,
                   substep: Substep) -> None:
        """``n`` sub-steps of ``h``: the step generator and micro-step table set the current references, ``substep``
        integrates ``rates`` over the sub-step, then the friction clamp may stop the rotor exactly."""
        coef = self._coef
        ia, ib, th, om = self._ia, self._ib, self._th, self._om
        e_in = e_fr = e_load = e_cu = e_visc = 0.0
        stuck = self._stuck
        t = self._t
        band, has_friction, record = shaft.band, shaft.has_friction, self.record
        gen = self._gen
        k_cur, ira, irb = self._k, self._ira, self._irb
        resistance, viscous, nr, inertia = coef.R, coef.D, coef.nr, coef.J
        for _ in range(n):
            if gen.velocity != 0.0 or gen.position != gen.target:
                k_cur, ira, irb = self._micro_step(h, k_cur, ira, irb)
            if record:
                self.segments.append(Segment(t, t + h, ira, irb, shaft.load, shaft.stiffness, shaft.theta_start))
            om_start = om
            if anchor is not None:
                anchor.at(nr * th)
            ia, ib, th, om, p, q, w, c, v = substep(rates, ia, ib, th, om, ira, irb, h, resistance, viscous)
            e_in, e_fr, e_load, e_cu, e_visc = e_in + p, e_fr + q, e_load + w, e_cu + c, e_visc + v
            # impulse clamp: a rotor whose speed crossed zero or ended inside the Karnopp band stops exactly if
            # friction holds it; the kinetic energy removed is friction loss
            stuck = has_friction and (om == 0.0 or om * om_start < 0.0 or -band <= om <= band) and _holds(
                coef, shaft, ia, ib, th)
            if stuck:
                e_fr += 0.5 * inertia * om * om
                om = 0.0
            t += h
        self._t = t
        self._k, self._ira, self._irb = k_cur, ira, irb
        self._ia, self._ib, self._th, self._om = ia, ib, th, om
        self._stuck = stuck
        self._book_energies(shaft, e_in, e_cu, e_visc, e_load, e_fr)
        if anchor is not None:
            self.recurrent_error_bound = max(self.recurrent_error_bound, anchor.bound)

    def _held_open(self, shaft: _Shaft) -> bool:
        """The bridge is open, no phase carries current and friction holds the rotor at rest: every sub-step of
        the freewheel kernel would leave the state as it is (nothing in it changes from one to the next)."""
        return (self._open_a and self._open_b and self._om == 0.0 and shaft.has_friction and not self.record
                and _holds(self._coef, shaft, self._ia, self._ib, self._th))

    def _hold_open(self, n: int, h: float, shaft: _Shaft) -> None:
        """:meth:`_integrate` of the freewheel kernel when :meth:`_held_open`: only the step generator (and the
        micro-step it commands) and the time move, sub-step by sub-step as there; no energy flows."""
        gen = self._gen
        k_cur, ira, irb, t = self._k, self._ira, self._irb, self._t
        for _ in range(n):
            if gen.velocity != 0.0 or gen.position != gen.target:
                k_cur, ira, irb = self._micro_step(h, k_cur, ira, irb)
            t += h
        self._t, self._k, self._ira, self._irb = t, k_cur, ira, irb
        self._om, self._stuck = 0.0, True
        self._book_energies(shaft, 0.0, 0.0, 0.0, 0.0, 0.0)  # the sub-steps' zeros (-0.0 + 0.0 is +0.0 there too)

    def _micro_step(self, h: float, k_cur: int, ira: float, irb: float) -> tuple[int, float, float]:
        """One sub-step of the moving step generator: the micro-step it commands and its current references."""
        k = round(self._gen.update(h) / self._theta_micro)
        if k == k_cur:
            return k_cur, ira, irb
        ira, irb = self._table[k % len(self._table)]
        return k, ira, irb

    def _book_energies(self, shaft: _Shaft, e_in: float, e_cu: float, e_visc: float, e_load: float,
                       e_fr: float) -> None:
        """Add a step's energies to the ledger (friction split by :meth:`_book_friction`)."""
        self._e_in += e_in
        self._e_cu += e_cu
        self._e_visc += e_visc
        self._e_load += e_load
        self._book_friction(shaft, e_fr)

    def _integrate_averaged(self, n: int, h: float, shaft: _Shaft) -> None:
        """:meth:`_integrate` of the averaged current loop's hot path (direct sin/cos, nothing recorded) in one
        compiled call (:func:`_averaged_substeps`)."""
        coef, gen = self._coef, self._gen
        (self._ia, self._ib, self._th, self._om, self._t, gen.position, gen.velocity, self._k, self._ira, self._irb,
         e_in, e_fr, e_load, e_cu, e_visc, self._stuck) = _averaged_substeps(
            averaged_constants(coef, shaft), n, h, self._ia, self._ib, self._th, self._om, self._t, gen.position,
            gen.velocity, gen.target, gen.speed_limit, gen.max_acceleration, self._k, self._ira, self._irb,
            self._table_array, self._theta_micro, coef.R, coef.D, coef.J, coef.km, coef.td, coef.nr,
            shaft.has_friction, shaft.band, shaft.load, shaft.stiffness, shaft.theta_start, shaft.cap_down,
            shaft.cap_up)
        self._book_energies(shaft, e_in, e_cu, e_visc, e_load, e_fr)

    def _averaged(self, shaft: _Shaft, anchor: _Anchor | None) -> tuple[Any, Substep]:
        """Averaged current loop: the hot path's rates (direct sin/cos) or the general ones (recurrent)."""
        if anchor is not None:
            return _general_rates(self._coef, shaft, anchor, "loop"), _rk4_energy
        return averaged_constants(self._coef, shaft), _rk4_averaged

    def _pwm(self, shaft: _Shaft, anchor: _Anchor | None) -> tuple[Rates, Substep]:
        """PWM-resolved chopper: each period in up to three pieces of constant bridge voltages (RK4 steps of at
        most ``substep``), the duty cycles from the regulator's averaged voltages at the period's start."""
        coef, drv = self._coef, self.driver

        def period(rates: Rates, ia: float, ib: float, th: float, om: float, ira: float, irb: float, h: float,
                   r: float, d: float) -> Increment:
            va, vb = self._regulated_voltages(ira, irb, ia, ib, th, om)
            self._va, self._vb = va, vb
            e_in = e_fr = e_load = e_cu = e_visc = 0.0
            for va_on, vb_on, length in _pwm_pieces(va, vb, coef.vs, h):
                pieces = max(1, math.ceil(length / drv.substep - 1e-9))
                for _piece in range(pieces):
                    if anchor is not None:
                        anchor.at(coef.nr * th)
                    ia, ib, th, om, p, q, w, c, v = _rk4_energy(rates, ia, ib, th, om, va_on, vb_on,
                                                                length / pieces, r, d)
                    e_in, e_fr, e_load, e_cu, e_visc = e_in + p, e_fr + q, e_load + w, e_cu + c, e_visc + v
            return ia, ib, th, om, e_in, e_fr, e_load, e_cu, e_visc

        return _general_rates(coef, shaft, anchor, "fixed"), period

    def _freewheel(self, shaft: _Shaft, anchor: _Anchor | None) -> tuple[Rates, Substep]:
        """Bridge open: currents freewheel through the diodes against the supply until they reach zero; a phase
        that reached zero stays open (its residual magnetic energy is the diode's loss)."""
        coef = self._coef
        live = [self._freewheel_rates(shaft, anchor)]
        sign_a, sign_b = self._sign_a, self._sign_b
        watch = [not self._open_a, not self._open_b]  # phases still conducting

        def substep(rates: Rates, ia: float, ib: float, th: float, om: float, ira: float, irb: float, h: float,
                    r: float, d: float) -> Increment:
            del rates, ira, irb
            if om == 0.0 and not (watch[0] or watch[1]) and _holds(coef, shaft, ia, ib, th):
                return ia, ib, th, om, 0.0, 0.0, 0.0, 0.0, 0.0  # no current, held at rest: nothing changes
            ia, ib, th, om, p, q, w, c, v = _rk4_energy(live[0], ia, ib, th, om, 0.0, 0.0, h, r, d)
            if (watch[0] and ia * sign_a <= 0.0) or (watch[1] and ib * sign_b <= 0.0):
                ia, ib, diode = self._diodes_block(ia, ib)
                watch[:] = [not self._open_a, not self._open_b]
                live[0] = self._freewheel_rates(shaft, anchor)
                c += diode
            return ia, ib, th, om, p, q, w, c, v

        return live[0], substep

    def _freewheel_rates(self, shaft: _Shaft, anchor: _Anchor | None) -> Rates:
        return _general_rates(self._coef, shaft, anchor, "freewheel", self._open_a, self._open_b, self._sign_a,
                              self._sign_b)

    def _diodes_block(self, ia: float, ib: float) -> tuple[float, float, float]:
        """Open the phases whose freewheeling current reached zero; returns the currents and the energy lost."""
        coef = self._coef
        lost = 0.0
        if not self._open_a and ia * self._sign_a <= 0.0:
            lost += 0.5 * coef.L * ia * ia + coef.M * ia * ib
            ia, self._open_a = 0.0, True
        if not self._open_b and ib * self._sign_b <= 0.0:
            lost += 0.5 * coef.L * ib * ib + coef.M * ia * ib
            ib, self._open_b = 0.0, True
        return ia, ib, lost

    def _book_friction(self, shaft: _Shaft, e_fr: float) -> None:
        """Split the step's friction loss ``e_fr`` between Coulomb, brake and gear by their share of the capacity
        in the direction the rotor moved; keep the friction torque acting at the end of the step."""
        moving_up = self._om > 0.0 or (self._om == 0.0 and self._th >= shaft.theta_start)
        gear = shaft.gear_up if moving_up else shaft.gear_down
        capacity = shaft.coulomb + shaft.brake + gear
        if capacity > 0.0:
            self._e_coul += e_fr * shaft.coulomb / capacity
            self._e_brake += e_fr * shaft.brake / capacity
            self._e_gear += e_fr * gear / capacity
        if self._stuck:
            x = self._coef.nr * self._th
            self._friction = -shaft_torque(self._coef.km, self._coef.td, self._ia, self._ib, math.sin(x), math.cos(x),
                                           shaft.load - shaft.stiffness * (self._th - shaft.theta_start))
        else:
            self._friction = -shaft.cap_up if self._om > 0.0 else (shaft.cap_down if self._om < 0.0 else 0.0)

    def _back_emf(self) -> tuple[float, float]:
        x = self._coef.nr * self._th
        kom = self._coef.km * self._om
        return -kom * math.sin(x), kom * math.cos(x)

    def _regulated_voltages(self, ira: float, irb: float, ia: float, ib: float, th: float, om: float,
                            ) -> tuple[float, float]:
        """The averaged regulator's clamped voltages at a state."""
        x = self._coef.nr * th
        kom = self._coef.km * om
        return _loop_voltages(self.motor, self.driver, ira, irb, ia, ib, -kom * math.sin(x), kom * math.cos(x))

    def _make_state(self) -> MotorState:
        mot = self.motor
        nr = mot.rotor_teeth
        x = nr * self._th
        msteps = self.driver.microsteps
        phi_cmd = self._k * (0.5 * math.pi / msteps)
        delta = x - phi_cmd
        slips = math.floor(delta / TWO_PI + 0.5)
        e_a, e_b = self._back_emf()
        return MotorState(
            time=self._t, theta=self._th, omega=self._om, i_a=self._ia, i_b=self._ib, v_a=self._va, v_b=self._vb,
            e_a=e_a, e_b=e_b, torque=electromagnetic_torque(mot, self._ia, self._ib, self._th),
            i_ref_a=self._ira if self._enabled else 0.0, i_ref_b=self._irb if self._enabled else 0.0,
            commanded_angle=self._k * self._theta_micro, load_angle=delta - TWO_PI * slips,
            lost_steps=4 * abs(slips), enabled=self._enabled, stuck=self._stuck, friction_torque=self._friction)


# -------------------------------------------------------------------------------------- integration kernels
#: ``rates(i_a, i_b, theta, omega, in_a, in_b) -> (di_a, di_b, domega, p_in, p_friction, p_load)``; ``in_a``,
#: ``in_b`` are the current references (averaged loop) or the bridge voltages (PWM pieces)
Rates = Callable[[float, float, float, float, float, float], tuple[float, float, float, float, float, float]]
#: ``(i_a, i_b, theta, omega, electrical in, friction, load work, copper, viscous)`` after a sub-step
Increment = tuple[float, float, float, float, float, float, float, float, float]
#: ``substep(rates, i_a, i_b, theta, omega, i_ref_a, i_ref_b, h, R, D) -> Increment`` (``rates``: a closure, or
#: the constants array of the compiled averaged kernel)
Substep = Callable[[Any, float, float, float, float, float, float, float, float, float], Increment]


@dataclass(frozen=True)
class _Coefficients:
    """The constants of eq. (1) and the driver the kernels read, computed once per drive."""

    R: float
    L: float
    M: float
    km: float
    nr: float
    D: float
    td: float
    J: float
    vs: float
    l_tau: float  #: L / tau
    m_tau: float  #: M / tau
    compensation: float  #: back-EMF feed-forward of the regulator

    @classmethod
    def of(cls, motor: StepperParams, driver: DriverParams) -> _Coefficients:
        tau = driver.current_loop_time_constant
        return cls(motor.phase_resistance, motor.phase_inductance, motor.mutual_inductance, motor.torque_constant,
                   float(motor.rotor_teeth), motor.viscous_friction, motor.detent_torque, motor.total_inertia,
                   driver.supply_voltage, motor.phase_inductance / tau, motor.mutual_inductance / tau,
                   driver.back_emf_compensation)


class _Shaft:
    """What acts on the shaft over one macro step besides the motor: the held load and the friction capacities
    (a plain slotted class: one is built per macro step)."""

    __slots__ = ("band", "brake", "cap_down", "cap_up", "coulomb", "gear_down", "gear_up", "has_friction", "load",
                 "stiffness", "theta_start")

    def __init__(self, motor: StepperParams, h: float, load: float, stiffness: float, theta_start: float,
                 brake: float) -> None:
        self.load = load  #: load torque at the step start [N*m]
        self.stiffness = stiffness  #: held-load stiffness [N*m/rad]
        self.theta_start = theta_start  #: rotor angle at the step start [rad]
        self.coulomb = motor.coulomb_friction  #: bearing friction capacity [N*m]
        self.brake = brake  #: brake holding capacity [N*m]
        #: gear mesh friction against motion in +theta and in -theta [N*m]
        self.gear_up, self.gear_down = gear_friction(load, motor.gear_efficiency, motor.gear_backdrive_efficiency)
        self.cap_up = self.coulomb + brake + self.gear_up  #: all friction against motion in +theta [N*m]
        self.cap_down = self.coulomb + brake + self.gear_down  #: all friction against motion in -theta [N*m]
        #: Karnopp velocity band: one sub-step's friction impulse [rad/s]
        self.band = 0.5 * max(self.cap_up, self.cap_down) * h / motor.total_inertia
        self.has_friction = self.cap_up > 0.0 or self.cap_down > 0.0


class _Anchor:
    """Sub-step start of the recurrent sin/cos evaluation (eq. 2) and the largest error bound it has seen."""

    def __init__(self) -> None:
        self.x = 0.0
        self.s = 0.0
        self.c = 1.0
        self.bound = 0.0

    def at(self, x: float) -> None:
        self.x, self.s, self.c = x, math.sin(x), math.cos(x)

    def sin_cos(self, x: float) -> tuple[float, float]:
        """Eq. (2) about the anchor: ``sin x ~ s + c dx``, ``cos x ~ c - s dx``; bound ``dx^2/2``."""
        dx = x - self.x
        self.bound = max(self.bound, step_error_bound(dx))
        return self.s + self.c * dx, self.c - self.s * dx


@numba.njit(cache=True)
def _supply_clamped(u: float, v: float, vs: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """A phase's voltage ``v`` clamped to the supply ``+-vs``, and ``u = v - R i - e`` corrected by as much."""
    if v > vs:
        return u + (vs - v), vs
    if v < -vs:
        return u - (vs + v), -vs
    return u, v


#: indices into the constants of :func:`averaged_constants`
(_R, _L, _M, _KM, _NR, _D, _TD, _VS, _M_TAU, _G_SELF, _LEAK, _INV_J, _L_DET, _M_DET, _TL0, _KLOAD, _TH_S, _BAND,
 _CAP_UP, _CAP_DOWN, _HAS_FRICTION) = range(21)


def averaged_constants(coef: _Coefficients, shaft: _Shaft) -> FloatArray:
    """What :func:`averaged_rates` reads, for one macro step: the drive's constants and the shaft's load and
    friction."""
    det = coef.L * coef.L - coef.M * coef.M
    return np.array([coef.R, coef.L, coef.M, coef.km, coef.nr, coef.D, coef.td, coef.vs, coef.m_tau,
                     coef.R + coef.l_tau, 1.0 - coef.compensation, 1.0 / coef.J, coef.L / det, coef.M / det,
                     shaft.load, shaft.stiffness, shaft.theta_start, shaft.band, shaft.cap_up, shaft.cap_down,
                     1.0 if shaft.has_friction else 0.0])


@numba.njit(cache=True)
def averaged_rates(k: FloatArray, ia: float, ib: float, th: float, om: float, ira: float, irb: float,
                   ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover - compiled
    """The hot path (compiled): averaged current loop, direct sin/cos; ``ira``, ``irb`` are the current references,
    ``k`` is :func:`averaged_constants`.

    :func:`regulator_voltages` rearranged: unclamped, ``u = v - R i - e = (R + L/tau)(i_ref - i) + (M/tau)(...)
    - (1 - c) e``, so the clamp only corrects ``u``.
    """
    R, vs, km = k[_R], k[_VS], k[_KM]
    g_self, m_tau = k[_G_SELF], k[_M_TAU]
    x = k[_NR] * th
    s = math.sin(x)
    c = math.cos(x)
    kom = km * om
    lom = k[_LEAK] * kom
    da = ira - ia
    db = irb - ib
    ua = g_self * da + m_tau * db + lom * s
    ub = g_self * db + m_tau * da - lom * c
    va = ua + R * ia - kom * s
    vb = ub + R * ib + kom * c
    ua, va = _supply_clamped(ua, va, vs)
    ub, vb = _supply_clamped(ub, vb, vs)
    tl = k[_TL0] - k[_KLOAD] * (th - k[_TH_S])
    tq = _shaft_torque(km, k[_TD], ia, ib, s, c, tl) - k[_D] * om
    band = k[_BAND]
    if k[_HAS_FRICTION] == 0.0:
        tf = 0.0
    elif om > band:
        tf = -k[_CAP_UP]
    elif om < -band:
        tf = k[_CAP_DOWN]
    else:
        tf = _static_friction(tq, k[_CAP_UP], k[_CAP_DOWN])
    l_det, m_det = k[_L_DET], k[_M_DET]
    return (l_det * ua - m_det * ub, l_det * ub - m_det * ua, (tq + tf) * k[_INV_J], va * ia + vb * ib, -tf * om,
            tl * om)


def _general_rates(coef: _Coefficients, shaft: _Shaft, anchor: _Anchor | None, source: str = "fixed",
                   open_a: bool = False, open_b: bool = False, sign_a: float = 1.0, sign_b: float = 1.0) -> Rates:
    """Every other case: ``source`` = ``"loop"`` (averaged regulator, ``in`` = references), ``"fixed"`` (bridge
    voltages ``in``) or ``"freewheel"`` (bridge off: a conducting phase sees ``-supply*sign(i)`` through its diodes,
    an open one carries no current); recurrent sin/cos (eq. 2) about ``anchor`` unless it is None."""
    R, L, M, km, nr, D, td, vs = coef.R, coef.L, coef.M, coef.km, coef.nr, coef.D, coef.td, coef.vs
    inv_j = 1.0 / coef.J
    inv_det = 1.0 / (L * L - M * M)
    tl0, kload, th_s = shaft.load, shaft.stiffness, shaft.theta_start
    band, cap_up, cap_down, has_friction = shaft.band, shaft.cap_up, shaft.cap_down, shaft.has_friction
    fw_a = 0.0 if open_a else -vs * sign_a
    fw_b = 0.0 if open_b else -vs * sign_b
    l_tau, m_tau, comp = coef.l_tau, coef.m_tau, coef.compensation
    regulated, fixed, coupled = source == "loop", source == "fixed", not (open_a or open_b)
    sin, cos = math.sin, math.cos

    def rates(ia: float, ib: float, th: float, om: float, in_a: float, in_b: float,
              ) -> tuple[float, float, float, float, float, float]:
        x = nr * th
        if anchor is None:
            s = sin(x)
            c = cos(x)
        else:
            s, c = anchor.sin_cos(x)
        ea, eb = -km * om * s, km * om * c
        if regulated:
            va, vb = regulator_voltages(R, l_tau, m_tau, comp, in_a, in_b, ia, ib, ea, eb)
            va, vb = _clamp(va, vs), _clamp(vb, vs)
        elif fixed:
            va, vb = in_a, in_b
        else:
            va, vb = fw_a, fw_b
        ua, ub = va - R * ia - ea, vb - R * ib - eb
        if coupled:
            dia, dib = (L * ua - M * ub) * inv_det, (L * ub - M * ua) * inv_det
        else:
            dia = 0.0 if open_a else ua / L
            dib = 0.0 if open_b else ub / L
        tl = tl0 - kload * (th - th_s)
        tq = shaft_torque(km, td, ia, ib, s, c, tl) - D * om
        if not has_friction:
            tf = 0.0
        elif om > band:
            tf = -cap_up
        elif om < -band:
            tf = cap_down
        else:
            tf = static_friction(tq, cap_up, cap_down)
        return dia, dib, (tq + tf) * inv_j, va * ia + vb * ib, -tf * om, tl * om

    return rates


@register_jitable(inline="always")  # plain Python when called from Python; inlined into compiled callers
def _rk4_stages(rates: Any, k: Any, ia: float, ib: float, th: float, om: float, in_a: float, in_b: float, h: float,
                r: float, d: float) -> Increment:
    """One classical RK4 step of ``rates(k, ...)`` (inputs held) and the energy increments over it with the same
    stage weights (copper ``r i^2``, viscous ``d omega^2``); interpreted (:func:`_rk4_energy`) or compiled
    (:func:`_rk4_averaged`)."""
    a1, b1, w1, p1, q1, l1 = rates(k, ia, ib, th, om, in_a, in_b)
    h2 = 0.5 * h
    ia2, ib2, om2 = ia + h2 * a1, ib + h2 * b1, om + h2 * w1
    a2, b2, w2, p2, q2, l2 = rates(k, ia2, ib2, th + h2 * om, om2, in_a, in_b)
    ia3, ib3, om3 = ia + h2 * a2, ib + h2 * b2, om + h2 * w2
    a3, b3, w3, p3, q3, l3 = rates(k, ia3, ib3, th + h2 * om2, om3, in_a, in_b)
    ia4, ib4, om4 = ia + h * a3, ib + h * b3, om + h * w3
    a4, b4, w4, p4, q4, l4 = rates(k, ia4, ib4, th + h * om3, om4, in_a, in_b)
    h6 = h / 6.0
    copper = h6 * r * (ia * ia + ib * ib + 2.0 * (ia2 * ia2 + ib2 * ib2 + ia3 * ia3 + ib3 * ib3)
                       + ia4 * ia4 + ib4 * ib4)
    viscous = h6 * d * (om * om + 2.0 * (om2 * om2 + om3 * om3) + om4 * om4)
    return (ia + h6 * (a1 + 2.0 * (a2 + a3) + a4), ib + h6 * (b1 + 2.0 * (b2 + b3) + b4),
            th + h6 * (om + 2.0 * (om2 + om3) + om4), om + h6 * (w1 + 2.0 * (w2 + w3) + w4),
            h6 * (p1 + 2.0 * (p2 + p3) + p4), h6 * (q1 + 2.0 * (q2 + q3) + q4), h6 * (l1 + 2.0 * (l2 + l3) + l4),
            copper, viscous)


def _apply(rates: Rates, ia: float, ib: float, th: float, om: float, in_a: float, in_b: float,
           ) -> tuple[float, float, float, float, float, float]:
    return rates(ia, ib, th, om, in_a, in_b)


def _rk4_energy(rates: Rates, ia: float, ib: float, th: float, om: float, in_a: float, in_b: float, h: float,
                r: float, d: float) -> Increment:
    """:func:`_rk4_stages` of a rates closure (the general kernels), interpreted."""
    return _rk4_stages(_apply, rates, ia, ib, th, om, in_a, in_b, h, r, d)


@numba.njit("UniTuple(f8, 9)(f8[::1], f8, f8, f8, f8, f8, f8, f8, f8, f8)", cache=True)  # ints convert: one build
def _rk4_averaged(k: FloatArray, ia: float, ib: float, th: float, om: float, ira: float, irb: float, h: float,
                  r: float, d: float) -> Increment:  # pragma: no cover - compiled
    """:func:`_rk4_stages` of :func:`averaged_rates`, compiled: the same bits as interpreted (no fastmath)."""
    return _rk4_stages(averaged_rates, k, ia, ib, th, om, ira, irb, h, r, d)


def _holds(coef: _Coefficients, shaft: _Shaft, ia: float, ib: float, th: float) -> bool:
    """Whether friction can hold a rotor at rest at ``th`` (:func:`_holds_at` of the step's shaft)."""
    return _holds_at(coef.km, coef.td, coef.nr, ia, ib, th, shaft.load, shaft.stiffness, shaft.theta_start,
                     shaft.cap_down, shaft.cap_up)


@register_jitable
def _holds_at(km: float, td: float, nr: float, ia: float, ib: float, th: float, load: float, stiffness: float,
              theta_start: float, cap_down: float, cap_up: float) -> bool:
    """Whether friction can hold a rotor at rest at ``th``: the rest of the shaft torque (:func:`shaft_torque`
    with the step's load ``load - stiffness (th - theta_start)``) lies within the capacities."""
    x = nr * th
    torque = _shaft_torque(km, td, ia, ib, math.sin(x), math.cos(x), load - stiffness * (th - theta_start))
    return -cap_down <= torque <= cap_up


#: what :func:`_averaged_substeps` returns: ia, ib, th, om, t, the generator's position and velocity, the
#: micro-step index and its references, the energies (in, friction, load, copper, viscous) and whether it stuck
AveragedEnd = tuple[float, float, float, float, float, float, float, int, float, float, float, float, float, float,
                    float, bool]


@numba.njit("Tuple((f8, f8, f8, f8, f8, f8, f8, i8, f8, f8, f8, f8, f8, f8, f8, b1))"
            "(f8[::1], i8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, i8, f8, f8, f8[:, ::1], f8,"
            " f8, f8, f8, f8, f8, f8, b1, f8, f8, f8, f8, f8, f8)", cache=True)
def _averaged_substeps(k: FloatArray, n: int, h: float, ia: float, ib: float, th: float, om: float, t: float,
                       position: float, velocity: float, target: float, speed_limit: float, max_acceleration: float,
                       k_cur: int, ira: float, irb: float, table: FloatArray, micro: float, resistance: float,
                       viscous: float, inertia: float, km: float, td: float, nr: float, has_friction: bool,
                       band: float, load: float, stiffness: float, theta_start: float, cap_down: float,
                       cap_up: float) -> AveragedEnd:  # pragma: no cover - compiled
    """:meth:`StepperDrive._integrate` of the averaged current loop, compiled as one call: the same sub-steps in
    the same order (step generator, micro-step references, :func:`_rk4_averaged`'s stages, the friction clamp),
    hence the same bits (no fastmath; ``test_stepper`` runs both loops and the interpreted one)."""
    e_in = e_fr = e_load = e_cu = e_visc = 0.0
    stuck = False
    n_table = table.shape[0]
    for _ in range(n):
        if velocity != 0.0 or position != target:
            position, velocity = profile_step(position, velocity, target, speed_limit, max_acceleration, h)
            index = round(position / micro)
            if index != k_cur:
                k_cur = index
                ira, irb = table[index % n_table, 0], table[index % n_table, 1]
        om_start = om
        ia, ib, th, om, p, q, w, c, v = _rk4_stages(averaged_rates, k, ia, ib, th, om, ira, irb, h, resistance,
                                                    viscous)
        e_in, e_fr, e_load, e_cu, e_visc = e_in + p, e_fr + q, e_load + w, e_cu + c, e_visc + v
        stuck = has_friction and (om == 0.0 or om * om_start < 0.0 or -band <= om <= band) and _holds_at(
            km, td, nr, ia, ib, th, load, stiffness, theta_start, cap_down, cap_up)
        if stuck:
            e_fr += 0.5 * inertia * om * om
            om = 0.0
        t += h
    return ia, ib, th, om, t, position, velocity, k_cur, ira, irb, e_in, e_fr, e_load, e_cu, e_visc, stuck


def _pwm_pieces(v_a: float, v_b: float, supply: float, h: float) -> list[tuple[float, float, float]]:
    """One PWM period ``h`` as pieces ``(v_a, v_b, length)`` of constant bridge voltages: each phase at
    ``+-supply`` for its duty fraction ``|v|/supply`` (unipolar, slow decay), then 0 V."""
    on_a, on_b = min(1.0, abs(v_a) / supply) * h, min(1.0, abs(v_b) / supply) * h
    full_a, full_b = math.copysign(supply, v_a), math.copysign(supply, v_b)
    cuts = sorted({0.0, on_a, on_b, h})
    pieces = []
    for start, end in itertools.pairwise(cuts):
        middle = 0.5 * (start + end)
        if end > start:
            pieces.append((full_a if middle < on_a else 0.0, full_b if middle < on_b else 0.0, end - start))
    return pieces


def _reference_table(driver: DriverParams) -> list[tuple[float, float]]:
    """Phase current references of one electrical turn (4*microsteps entries), looked up by index mod length."""
    return [current_references(k, driver.microsteps, driver.current_limit) for k in range(4 * driver.microsteps)]


# ------------------------------------------------------------------------------------------ reference solution
def _clamp_events(args: tuple[Any, ...]) -> list[Any]:
    """Event functions ``v_raw -+ supply_voltage`` of both phases: the kinks of the voltage clamp."""
    motor, driver, i_ref_a, i_ref_b = args[0], args[1], args[2], args[3]
    tau = driver.current_loop_time_constant
    r, l_tau, m_tau = motor.phase_resistance, motor.phase_inductance / tau, motor.mutual_inductance / tau
    vs, comp = driver.supply_voltage, driver.back_emf_compensation
    km, nr = motor.torque_constant, motor.rotor_teeth

    def raw(y: Sequence[float]) -> tuple[float, float]:
        x = nr * y[2]
        kom = km * y[3]
        return regulator_voltages(r, l_tau, m_tau, comp, i_ref_a, i_ref_b, y[0], y[1], -kom * math.sin(x),
                                  kom * math.cos(x))

    def make(phase: int, sign: float) -> Any:
        def event(t: float, y: Sequence[float], *_: Any) -> float:
            return float(raw(y)[phase] - sign * vs)

        event.terminal = True  # type: ignore[attr-defined]
        event.direction = 0.0  # type: ignore[attr-defined]
        return event

    return [make(0, 1.0), make(0, -1.0), make(1, 1.0), make(1, -1.0)]


def _radau_segment(t0: float, t1: float, y: list[float], args: tuple[Any, ...], rtol: float,
                   atol: float | Sequence[float]) -> list[float]:
    """Radau over one constant-input segment, restarted at every kink of the voltage clamp (smooth pieces)."""
    from scipy.integrate import solve_ivp

    events = _clamp_events(args)
    t = t0
    for _ in range(10000):
        sol = solve_ivp(rhs, (t, t1), y, method="Radau", rtol=rtol, atol=atol, args=args, jac=jacobian,
                        events=events)
        if not sol.success:
            raise RuntimeError(f"Radau reference failed on [{t}, {t1}] s: {sol.message}")
        y = [float(v) for v in sol.y[:, -1]]
        if sol.status != 1:
            return y
        fired = next(k for k, te in enumerate(sol.t_events) if len(te))
        t = float(sol.t_events[fired][0])
        y = [float(v) for v in sol.y_events[fired][0]]
        # the event that fired may only fire again in the opposite direction (no re-trigger at the restart)
        g_before = events[fired](t, sol.y[:, max(0, sol.y.shape[1] - 2)])
        for k, ev in enumerate(events):
            ev.direction = (1.0 if g_before > 0.0 else -1.0) if k == fired else 0.0
        if t >= t1:
            return y
    raise RuntimeError(f"Radau reference: too many clamp switchings on [{t0}, {t1}] s")


def merge_segments(segments: Sequence[Segment]) -> list[Segment]:
    """Consecutive sub-step segments with identical inputs joined into one (fewer solver restarts)."""
    merged: list[Segment] = []
    for seg in segments:
        last = merged[-1] if merged else None
        if last is not None and (last.i_ref_a, last.i_ref_b, last.load_torque, last.load_stiffness,
                                 last.theta_start) == (seg.i_ref_a, seg.i_ref_b, seg.load_torque,
                                                       seg.load_stiffness, seg.theta_start):
            merged[-1] = Segment(last.t0, seg.t1, last.i_ref_a, last.i_ref_b, last.load_torque,
                                 last.load_stiffness, last.theta_start)
        else:
            merged.append(seg)
    return merged


def reference_trajectory(motor: StepperParams, driver: DriverParams, segments: Sequence[Segment],
                         y0: Sequence[float], rtol: float = 1e-10,
                         atol: float | Sequence[float] = (1e-9, 1e-9, 1e-12, 1e-9),
                         ) -> tuple[list[float], list[list[float]]]:
    """Integrate :func:`rhs` with ``solve_ivp(method="Radau")`` segment by segment over recorded ``segments``.

    ``atol`` is per state ``[i_a [A], i_b [A], theta [rad], omega [rad/s]]``.

    Consecutive segments with identical inputs are merged, and each segment is split at the kinks of the
    chopper's voltage clamp (terminal events), so Radau integrates smooth pieces. Returns the merged segment
    end times and the states ``[i_a, i_b, theta, omega]`` there (first entry: ``y0`` at the first segment's start).
    """
    merged = merge_segments(segments)
    y = [float(v) for v in y0]
    times = [merged[0].t0 if merged else 0.0]
    states = [list(y)]
    for seg in merged:
        args = (motor, driver, seg.i_ref_a, seg.i_ref_b, seg.load_torque, seg.load_stiffness, seg.theta_start)
        y = _radau_segment(seg.t0, seg.t1, y, args, rtol, atol)
        times.append(seg.t1)
        states.append(list(y))
    return times, states


@dataclass(frozen=True)
class SolverComparison:
    """Cost and error of ``solver="recurrent"`` (eq. 2) against the direct sin/cos evaluation."""

    direct_cpu_per_step: float  #: CPU time per macro step [s], direct sin/cos
    recurrent_cpu_per_step: float  #: CPU time per macro step [s], recurrent approximation
    max_theta_difference: float  #: largest |theta_recurrent - theta_direct| over the run [rad]
    error_bound: float  #: largest a-priori per-evaluation bound (Nr d theta)^2/2 seen
    steps: int

    def __str__(self) -> str:
        return (f"direct {self.direct_cpu_per_step * 1e6:.1f} us/step, recurrent "
                f"{self.recurrent_cpu_per_step * 1e6:.1f} us/step over {self.steps} macro steps; "
                f"max |d theta| = {self.max_theta_difference:.3g} rad; per-evaluation bound "
                f"(Nr dtheta)^2/2 <= {self.error_bound:.3g}")


def compare_solvers(motor: StepperParams, driver: DriverParams, target: float, duration: float = 0.1,
                    dt: float = 1e-3, load_torque: float = 0.0) -> SolverComparison:
    """Run the same move with ``solver="direct"`` and ``"recurrent"``; return cost and difference."""
    from prosthesis_base.params import replace

    runs: dict[str, tuple[float, list[float], float]] = {}
    steps = round(duration / dt)
    for solver in ("direct", "recurrent"):
        drive = StepperDrive(motor, replace(driver, solver=solver))
        drive.command(target)
        thetas: list[float] = []
        t0 = _time.process_time()
        for _ in range(steps):
            thetas.append(drive.advance(dt, load_torque).theta)
        runs[solver] = (_time.process_time() - t0, thetas, drive.recurrent_error_bound)
    diff = max(abs(a - b) for a, b in zip(runs["direct"][1], runs["recurrent"][1], strict=True))
    return SolverComparison(runs["direct"][0] / steps, runs["recurrent"][0] / steps, diff, runs["recurrent"][2],
                            steps)


# -------------------------------------------------------------------------------------------------- presets
_IGNORED_KEYS = frozenset({"use_sim_time"})


def split_parameters(values: dict[str, Any]) -> tuple[StepperParams, DriverParams]:
    """Build the two parameter classes from one flat mapping of ``stepper_driver`` ROS parameters."""
    motor_keys = {k for k in StepperParams.__dataclass_fields__}
    driver_keys = {k for k in DriverParams.__dataclass_fields__}
    unknown = sorted(set(values) - motor_keys - driver_keys - _IGNORED_KEYS)
    if unknown:
        raise ConfigError("unknown stepper_driver parameter(s): " + ", ".join(unknown))
    motor = from_mapping(StepperParams, {k: v for k, v in values.items() if k in motor_keys})
    driver = from_mapping(DriverParams, {k: v for k, v in values.items() if k in driver_keys})
    return motor, driver


def stepper_preset(name: str) -> tuple[StepperParams, DriverParams]:
    """Load a motor preset from ``config/``: ``"pm48"``, ``"nema17_17hs4401"`` (or ``motor_<name>``, a path).

    Reads the ``/**`` then the ``stepper_driver`` sections (:func:`prosthesis_base.config.node_params`).
    """
    return split_parameters(stepper_preset_values(name))


def stepper_preset_values(name: str) -> dict[str, Any]:
    """The flat ``stepper_driver`` parameter dict of a preset (``/**`` section first, then the node's)."""
    path = Path(name)
    if not path.suffix:
        stem = name if name.startswith("motor_") else f"motor_{name}"
        path = config_dir() / f"{stem}.yaml"
    if not path.is_file():
        available = sorted(p.stem.removeprefix("motor_") for p in config_dir().glob("motor_*.yaml"))
        raise ConfigError(f"stepper preset {name!r} not found ({path}); available: {', '.join(available)}")
    values = node_params(read_params_file(path), "stepper_driver")
    if not values:
        raise ConfigError(f"{path}: no stepper_driver: ros__parameters: section")
    return values


__all__: list[str] = [
    "EnergyLedger",
    "MotorState",
    "Segment",
    "SolverComparison",
    "StepperDrive",
    "StepperParams",
    "clamp_gain",
    "clamp_gain_array",
    "compare_solvers",
    "config_dir",
    "electromagnetic_torque",
    "jacobian",
    "operating_current",
    "operating_current_array",
    "pullout_current",
    "pullout_current_array",
    "pullout_load_angle",
    "pullout_load_angle_array",
    "reference_trajectory",
    "regulated_current",
    "regulator_saturates",
    "regulator_voltages",
    "rhs",
    "shaft_torque",
    "split_parameters",
    "static_friction",
    "stepper_preset",
    "stepper_preset_values",
    "voltage_limited_current",
]
