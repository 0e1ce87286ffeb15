"""The pull-out limit the design sweep stands on: the current loop's analytic figure, or the steady held load.

At every speed the sweep checks, it needs each design's torque-axis current at pull-out: ``Km`` times it, less the
motor's friction, is the largest load the motor carries there. Two values of that:

- :data:`CURRENT_LOOP`: the averaged regulator's analytic limit (:func:`pullout_current_array`), whatever driver
  the configuration names; cheap, the library's default.
- :class:`SteadyPullout`: the load the motor holds steadily with the configuration's driver
  (:func:`prosthesis_sim.design.pullout.steady_point`, the motor alone, any chopper), for each distinct
  (current limit, supply) on the speed grid of :func:`prosthesis_sim.design.pullout.speed_grid`, linear in speed
  between its points, zero beyond the last, the analytic figure at standstill (the regulator sets the current
  there). A held load ``T`` is the current ``(T + D omega + T_c) / Km``. ``prosthesis design sweep`` uses it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from prosthesis_base.params import replace
from prosthesis_sim.design.pullout import PULLOUT_LOAD_ANGLE, friction_torque, held_load, speed_grid
from prosthesis_sim.models.driver import DriverParams
from prosthesis_sim.models.stepper.loop import pullout_current, pullout_current_array
from prosthesis_sim.models.stepper.params import StepperParams
from prosthesis_sim.models.stepper.rates import holding_torque

FloatArray = npt.NDArray[np.float64]


class PulloutLimit(Protocol):
    """Torque-axis current at pull-out on broadcast arrays of speed, current limit and supply voltage [A]."""

    def currents(self, motor: StepperParams, driver: DriverParams, speeds: FloatArray, current_limit: FloatArray,
                 supply_voltage: FloatArray, pullout_angle: FloatArray | None = None) -> FloatArray: ...

    def current(self, motor: StepperParams, driver: DriverParams, omega: float) -> float:
        """The same at one speed, with the driver's own current limit and supply."""
        ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class CurrentLoop:
    """The current loop's analytic limit (:func:`pullout_current_array`)."""

    def currents(self, motor: StepperParams, driver: DriverParams, speeds: FloatArray, current_limit: FloatArray,
                 supply_voltage: FloatArray, pullout_angle: FloatArray | None = None) -> FloatArray:
        return pullout_current_array(motor, driver, speeds, current_limit, supply_voltage, pullout_angle)

    def current(self, motor: StepperParams, driver: DriverParams, omega: float) -> float:
        return pullout_current(motor, driver, omega)

    def describe(self) -> str:
        return "the averaged regulator's current-loop limit"


CURRENT_LOOP = CurrentLoop()


@dataclass(frozen=True)
class SteadyPullout:
    """The steady held load with the configuration's driver, ``points`` speeds per (current, supply) (module doc)."""

    points: int = 8

    def currents(self, motor: StepperParams, driver: DriverParams, speeds: FloatArray, current_limit: FloatArray,
                 supply_voltage: FloatArray, pullout_angle: FloatArray | None = None) -> FloatArray:
        del pullout_angle
        w, amps, volts = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (speeds, current_limit,
                                                                                    supply_voltage)))
        out = np.empty(w.shape)
        pairs = np.unique(np.stack([amps.ravel(), volts.ravel()], axis=1), axis=0)
        for amp, volt in pairs:
            at = (amps == amp) & (volts == volt)
            grid, held = held_curve(motor, replace(driver, current_limit=float(amp), supply_voltage=float(volt)),
                                    self.points)
            out[at] = np.interp(w[at], grid, held, right=0.0)
        friction = np.array([friction_torque(motor, driver, float(x)) for x in w.ravel()]).reshape(w.shape)
        result: FloatArray = (out + friction) / holding_torque(motor, 1.0, PULLOUT_LOAD_ANGLE)
        return result

    def current(self, motor: StepperParams, driver: DriverParams, omega: float) -> float:
        one = np.ones(1)
        return float(self.currents(motor, driver, omega * one, driver.current_limit * one,
                                   driver.supply_voltage * one)[0])

    def describe(self) -> str:
        return f"the steady pull-out (held load, {self.points} speeds per current and supply)"


@functools.lru_cache(maxsize=512)
def held_curve(motor: StepperParams, driver: DriverParams, points: int) -> tuple[FloatArray, FloatArray]:
    """Speeds (0 first) and the load held at each [rad/s], [N*m]: at 0 the analytic pull-out torque less the
    Coulomb friction, elsewhere :func:`held_load` (the load :func:`steady_point` holds) of the motor alone (ideal
    gear) with ``driver``."""
    alone = replace(motor, gear_efficiency=1.0, gear_backdrive_efficiency=1.0)
    speeds = speed_grid(alone, driver, points)
    standstill = (holding_torque(alone, pullout_current(alone, driver, 0.0), PULLOUT_LOAD_ANGLE)
                  - friction_torque(alone, driver, 0.0))
    held = [standstill] + [held_load(alone, driver, w) for w in speeds]
    return np.array([0.0, *speeds]), np.array(held)
