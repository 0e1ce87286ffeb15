"""The fixed-off-time PWM chopper of a bought stepper driver (A4988, DRV8825), resolved switch by switch.

Each phase's H-bridge is in one of three states: ON (``+V`` toward the reference's sign), FAST decay (``-V``: the
bridge reversed, the current returns to the supply) or SLOW decay (``0 V``: the winding shorted through the low
sides). The sequence per phase is the chips' (A4988 and DRV8825 datasheets, "current regulation"):

- ON: after the blanking time ``t_blank`` the current-sense comparator watches ``sign(i_ref) i``; when it reaches
  ``|i_ref|`` (the micro-step table's value times ``current_limit``: the DAC times ``V_ref / (8 R_sense)``) the
  bridge turns off for the fixed off-time ``t_off``;
- OFF: fast decay for ``fraction * t_off`` then slow decay for the rest (``decay``: ``slow`` is fraction 0, ``fast``
  fraction 1, ``mixed`` the ``fast_decay_fraction`` every period, ``auto_mixed`` the chips' rule: slow decay while
  the last micro-step raised the phase's ``|i_ref|``, mixed decay after one that lowered it);
- synchronous rectification with zero-current detection: a decaying current that reaches zero stays at zero for
  the rest of the off-time (the phase is open; the body diodes conducting against a back-EMF above the supply are
  left out);
- after ``t_off`` the bridge turns on again (a reference of zero turns it on for the blanking time only).

Between switching decisions the bridge voltages are constant and eq. (1) is integrated with RK4 steps of
``chopper_step`` (:func:`bridge_rates`, the ``"fixed"`` source of
:func:`~prosthesis_sim.models.stepper.rates.general_rates` rearranged; ``test_chopper.py`` ties them); the comparator
and the timers are sampled at the step's boundaries. The whole macro step runs compiled as one call
(:func:`chopper_substeps`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from prosthesis_sim.models.driver import DriverParams, profile_step
from prosthesis_sim.models.stepper.kernels import FloatArray, _holds_at, rk4_stages
from prosthesis_sim.models.stepper.rates import Coefficients, Shaft, friction_torque, shaft_torque

ON, FAST, SLOW, OPEN = 0.0, 1.0, 2.0, 3.0  #: bridge states of a phase (OPEN: decayed to zero, bridge off)
DECAY_FRACTIONS = {"slow": 0.0, "fast": 1.0}  #: fast-decay share of the off-time of the fixed decay modes
#: per phase in the state array: state, time in state [s], fast share of this off-time, sign, |i_ref| fell
(_STATE, _TIMER, _FAST_SHARE, _SIGN, _FELL) = range(5)
PHASE_SLOTS = 5

#: indices into the constants of :func:`bridge_constants`
(_R, _L, _M, _KM, _NR, _D, _TD, _INV_J, _L_DET, _M_DET, _TL0, _KLOAD, _TH_S, _BAND, _CAP_UP, _CAP_DOWN,
 _HAS_FRICTION, _OPEN_A, _OPEN_B) = range(19)


def initial_state(i_ref_a: float, i_ref_b: float) -> FloatArray:
    """Both bridges ON at the start of a period, the sign of each phase that of its reference."""
    state = np.zeros(2 * PHASE_SLOTS)
    state[_SIGN] = 1.0 if i_ref_a >= 0.0 else -1.0
    state[PHASE_SLOTS + _SIGN] = 1.0 if i_ref_b >= 0.0 else -1.0
    return state


def decay_fraction(driver: DriverParams) -> tuple[float, bool]:
    """The fast-decay share of the off-time and whether it applies only after a falling micro-step (auto_mixed)."""
    if driver.decay in DECAY_FRACTIONS:
        return DECAY_FRACTIONS[driver.decay], False
    return driver.fast_decay_fraction, driver.decay == "auto_mixed"


def bridge_constants(coef: Coefficients, shaft: Shaft) -> FloatArray:
    """What :func:`bridge_rates` reads, for one macro step (the open flags are set per step by the kernel)."""
    det = coef.L * coef.L - coef.M * coef.M
    return np.array([coef.R, coef.L, coef.M, coef.km, coef.nr, coef.D, coef.td, 1.0 / coef.J, coef.L / det,
                     coef.M / det, shaft.load, shaft.stiffness, shaft.theta_start, shaft.band, shaft.cap_up,
                     shaft.cap_down, 1.0 if shaft.has_friction else 0.0, 0.0, 0.0])


@numba.njit(cache=True, inline="always")
def bridge_rates(k: FloatArray, ia: float, ib: float, th: float, om: float, va: float, vb: float,
                 ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover - compiled
    """Eq. (1) with the bridge voltages ``va``, ``vb`` held: ``(di_a, di_b, domega, p_in, p_friction, p_load)``;
    an open phase (``k[_OPEN_A]``) carries no current and decouples."""
    R, km = k[_R], k[_KM]
    x = k[_NR] * th
    s = math.sin(x)
    c = math.cos(x)
    ua = va - R * ia + km * om * s
    ub = vb - R * ib - km * om * c
    open_a, open_b = k[_OPEN_A] != 0.0, k[_OPEN_B] != 0.0
    if open_a or open_b:
        dia = 0.0 if open_a else ua / k[_L]
        dib = 0.0 if open_b else ub / k[_L]
    else:
        dia, dib = k[_L_DET] * ua - k[_M_DET] * ub, k[_L_DET] * ub - k[_M_DET] * ua
    tl = k[_TL0] - k[_KLOAD] * (th - k[_TH_S])
    tq = shaft_torque(km, k[_TD], ia, ib, s, c, tl) - k[_D] * om
    tf = friction_torque(tq, om, k[_BAND], k[_CAP_UP], k[_CAP_DOWN], k[_HAS_FRICTION] != 0.0)
    return dia, dib, (tq + tf) * k[_INV_J], va * ia + vb * ib, -tf * om, tl * om


@numba.njit(cache=True)
def _switch(st: FloatArray, o: int, i: float, i_ref: float, h: float, t_off: float, t_blank: float,
            fraction: float, auto: bool) -> None:  # pragma: no cover - compiled
    """Advance one phase's state machine by ``h`` and take the switching decision at the step's end."""
    st[o + _TIMER] += h
    state, timer = st[o + _STATE], st[o + _TIMER]
    if state == ON:
        if timer >= t_blank and st[o + _SIGN] * i >= abs(i_ref):
            share = fraction if (not auto or st[o + _FELL] != 0.0) else 0.0
            st[o + _STATE], st[o + _TIMER], st[o + _FAST_SHARE] = (FAST if share > 0.0 else SLOW), 0.0, share
        return
    if timer >= t_off:
        st[o + _STATE], st[o + _TIMER] = ON, 0.0
    elif state == FAST and timer >= st[o + _FAST_SHARE] * t_off:
        st[o + _STATE] = SLOW


@numba.njit(cache=True)
def _new_reference(st: FloatArray, o: int, old: float, new: float) -> None:  # pragma: no cover - compiled
    """A micro-step changed a phase's reference: note whether ``|i_ref|`` fell (auto_mixed); a reversed sign
    turns the bridge on in the new direction at once (the phase bit of the chips' table)."""
    if abs(new) != abs(old):
        st[o + _FELL] = 1.0 if abs(new) < abs(old) else 0.0
    sign = 1.0 if new > 0.0 else -1.0
    if new != 0.0 and sign != st[o + _SIGN]:
        st[o + _SIGN], st[o + _STATE], st[o + _TIMER] = sign, ON, 0.0


@numba.njit(cache=True)
def _bridge_voltage(st: FloatArray, o: int, vs: float) -> float:  # pragma: no cover - compiled
    state, sign = st[o + _STATE], float(st[o + _SIGN])
    if state == ON:
        return sign * vs
    if state == FAST:
        return -sign * vs
    return 0.0


@numba.njit(cache=True)
def _zero_crossing(st: FloatArray, o: int, i: float) -> bool:  # pragma: no cover - compiled
    """A decaying current that reached zero (or reversed) opens the phase until the off-time ends."""
    state = st[o + _STATE]
    if state != ON and state != OPEN and st[o + _SIGN] * i <= 0.0:
        st[o + _STATE] = OPEN
        return True
    return False


#: what :func:`chopper_substeps` returns: ia, ib, th, om, t, the generator's position and velocity, the
#: micro-step index and its references, the energies (in, friction, load, copper, viscous, diode), whether it
#: stuck, and the mean bridge voltages
ChopperEnd = tuple[float, float, float, float, float, float, float, int, float, float, float, float, float, float,
                   float, float, bool, float, float]


@numba.njit(cache=True)
def chopper_substeps(k: FloatArray, st: FloatArray, n: int, h: float, ia: float, ib: float, th: float, om: float,
                     t: float, position: float, velocity: float, target: float, speed_limit: float,
                     max_acceleration: float, k_cur: int, ira: float, irb: float, table: FloatArray, micro: float,
                     vs: float, t_off: float, t_blank: float, fraction: float, auto: bool,
                     ) -> ChopperEnd:  # pragma: no cover - compiled
    """``n`` chopper steps of ``h``: step generator, micro-step table (noting which phases' ``|i_ref|`` fell),
    both bridges' state machines, RK4 of :func:`bridge_rates`, the friction clamp (as
    :func:`~prosthesis_sim.models.stepper.kernels.averaged_substeps`)."""
    e_in = e_fr = e_load = e_cu = e_visc = e_diode = 0.0
    sum_va = sum_vb = 0.0
    stuck = False
    n_table = table.shape[0]
    r, d, inertia, L, M = k[_R], k[_D], 1.0 / k[_INV_J], k[_L], k[_M]
    band, has_friction = k[_BAND], k[_HAS_FRICTION] != 0.0
    b = PHASE_SLOTS
    for _ in range(n):
        if velocity != 0.0 or position != target:
            position, velocity = profile_step(position, velocity, target, speed_limit, max_acceleration, h)
            index = round(position / micro)
            if index != k_cur:
                k_cur = index
                na, nb = table[index % n_table, 0], table[index % n_table, 1]
                _new_reference(st, 0, ira, na)
                _new_reference(st, b, irb, nb)
                ira, irb = na, nb
        va, vb = _bridge_voltage(st, 0, vs), _bridge_voltage(st, b, vs)
        k[_OPEN_A] = 1.0 if st[_STATE] == OPEN else 0.0
        k[_OPEN_B] = 1.0 if st[b + _STATE] == OPEN else 0.0
        om_start = om
        ia, ib, th, om, p, q, w, c, v = rk4_stages(bridge_rates, k, ia, ib, th, om, va, vb, h, r, d)
        e_in, e_fr, e_load, e_cu, e_visc = e_in + p, e_fr + q, e_load + w, e_cu + c, e_visc + v
        sum_va += va
        sum_vb += vb
        if _zero_crossing(st, 0, ia):
            e_diode += 0.5 * L * ia * ia + M * ia * ib
            ia = 0.0
        if _zero_crossing(st, b, ib):
            e_diode += 0.5 * L * ib * ib + M * ia * ib
            ib = 0.0
        _switch(st, 0, ia, ira, h, t_off, t_blank, fraction, auto)
        _switch(st, b, ib, irb, h, t_off, t_blank, fraction, auto)
        stuck = has_friction and (om == 0.0 or om * om_start < 0.0 or -band <= om <= band) and _holds_at(
            k[_KM], k[_TD], k[_NR], ia, ib, th, k[_TL0], k[_KLOAD], k[_TH_S], k[_CAP_DOWN], k[_CAP_UP])
        if stuck:
            e_fr += 0.5 * inertia * om * om
            om = 0.0
        t += h
    return (ia, ib, th, om, t, position, velocity, k_cur, ira, irb, e_in, e_fr, e_load, e_cu, e_visc, e_diode,
            stuck, sum_va / n, sum_vb / n)
