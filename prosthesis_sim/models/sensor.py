"""Fingertip force sensor: range, first-order lag, bias, noise, quantization, saturation, sample-and-hold.

The paper (section 5 and its closing remarks) claims that the forces and moments it determines "make it possible
to form requirements for force sensors from one to 150 N"; the defaults ``range_min`` = 1 N and
``range_max`` = 150 N are that claim. Everything else (noise, rate, lag, resolution) is an assumption typical of
a small strain-gauge or FSR fingertip sensor with its amplifier and ADC, and is a parameter.

Signal chain, in this order:

1. The sensing element follows the true normal force through a first-order lag ``τ ẏ = u − y``, integrated
   exactly with the input held at the value passed in each call: ``y ← u + (y − u)·exp(−Δt/τ)``. It starts
   unloaded (``y = 0``).
2. At each sample instant ``n / rate`` (the first call that reaches it) the electronics read
   ``y + bias + noise`` with Gaussian noise from ``numpy.random.Generator(PCG64(seed))``. Below ``range_min``
   the element does not resolve force (it also cannot sense pulling): the output is ``bias + noise`` (noise
   around zero) and ``below_range`` is set. Above ``range_max`` the output clips to ``range_max`` and
   ``saturated`` is set.
3. The value is quantized to ``resolution`` (0 = off) and held until the next sample instant.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from prosthesis_base.errors import ProsthesisError
from prosthesis_base.params import param, positive, require, validate
from prosthesis_base.records import record

#: Tolerance on sample instants, in sample periods (absorbs rounding of accumulated time steps).
_INSTANT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ForceSensorParams:
    """Force sensor parameters (ROS node ``force_sensor``).

    ``range_min``/``range_max`` are the paper's 1–150 N claim; the rest are assumptions (see module doc).
    """

    range_min: float = param(1.0, "smallest force the sensor resolves (paper: 1 N)", "N", 0.0)
    range_max: float = positive(150.0, "largest force before saturation (paper: 150 N)", "N")
    noise_std: float = param(0.05, "standard deviation of the white measurement noise", "N", 0.0)
    rate: float = positive(500.0, "sample rate of the sensor electronics", "Hz", 1.0e6)
    bias: float = param(0.0, "constant offset added to every reading", "N")
    resolution: float = param(0.01, "quantization step of the reading; 0 = no quantization", "N", 0.0)
    time_constant: float = param(0.002, "first-order lag of the sensing element; 0 = none", "s", 0.0, 10.0)
    seed: int = param(0, "seed of the noise generator (PCG64)", "", 0, 2**63 - 1)

    def __post_init__(self) -> None:
        validate(self)
        require(
            self.range_min < self.range_max,
            "range_min",
            self.range_min,
            f"must be smaller than range_max = {self.range_max} N",
            "N",
        )
        require(
            self.resolution < self.range_max - self.range_min,
            "resolution",
            self.resolution,
            f"must be smaller than the span range_max - range_min = {self.range_max - self.range_min} N",
            "N",
        )
        require(
            isinstance(self.seed, int) and not isinstance(self.seed, bool),
            "seed",
            self.seed,
            "must be a whole number",
        )


@record
class SensorReading:
    """What the sensor reports."""

    force: float  #: reported normal force [N], positive when pressing
    saturated: bool  #: the force exceeded range_max; force reads range_max
    below_range: bool  #: the force was below range_min; force is noise around the bias
    valid: bool  #: inside [range_min, range_max]: neither saturated nor below range
    stamp: float  #: time the held sample was taken [s]
    fresh: bool  #: this call took a new sample (False: the held one is returned)


class SensorTimeError(ProsthesisError, ValueError):
    """Time went backwards, or a time or force is not finite."""


def lag_step(state: float, target: float, dt: float, time_constant: float) -> float:
    """Exact first-order lag over ``dt`` with the input held at ``target``: ``u + (y − u)·exp(−Δt/τ)``."""
    if time_constant <= 0.0:
        return target
    return target + (state - target) * math.exp(-dt / time_constant)


def quantize(value: float, resolution: float) -> float:
    """Round to the nearest multiple of ``resolution`` (0 = unchanged)."""
    if resolution <= 0.0:
        return value
    return round(value / resolution) * resolution


class ForceSensor:
    """Fingertip force sensor with exact lag, seeded noise and sample-and-hold at ``rate``. Deterministic."""

    def __init__(self, params: ForceSensorParams) -> None:
        self.params = params
        self._rng = np.random.Generator(np.random.PCG64(params.seed))
        self._element = 0.0
        self._last_time: float | None = None
        self._next_index = 0
        self._held: SensorReading | None = None

    def retune(self, params: ForceSensorParams) -> None:
        """Take new parameters between two samples, keeping the element's filter state, the held reading and the
        noise generator's stream (a new ``seed`` does not restart it: the seed names the stream a run starts
        with). The next sample instant follows the new ``rate`` from the held sample's time."""
        self.params = params
        if self._held is not None:
            self._next_index = math.floor(self._held.stamp * params.rate + _INSTANT_TOLERANCE) + 1

    @property
    def element_force(self) -> float:
        """Force the sensing element feels after the lag [N] (before noise, range and quantization)."""
        return self._element

    def sample(self, t: float, true_force: float) -> SensorReading:
        """Advance to time ``t`` [s] (non-decreasing) with the true contact force ``true_force`` [N]."""
        self._advance_element(t, true_force)
        if self._held is not None and not self._due(t):
            return dataclasses.replace(self._held, fresh=False)
        self._held = self._measure(t)
        self._next_index = math.floor(t * self.params.rate + _INSTANT_TOLERANCE) + 1
        return self._held

    def _advance_element(self, t: float, true_force: float) -> None:
        if not (math.isfinite(t) and math.isfinite(true_force)):
            raise SensorTimeError(f"t = {t} s, true_force = {true_force} N: both must be finite")
        if self._last_time is not None and t < self._last_time:
            raise SensorTimeError(f"t = {t} s: must not be earlier than the last sample time {self._last_time} s")
        dt = 0.0 if self._last_time is None else t - self._last_time
        self._element = lag_step(self._element, true_force, dt, self.params.time_constant)
        self._last_time = t

    def _due(self, t: float) -> bool:
        return t * self.params.rate >= self._next_index - _INSTANT_TOLERANCE

    def _measure(self, t: float) -> SensorReading:
        p = self.params
        noise = float(self._rng.normal(0.0, p.noise_std))
        below = self._element < p.range_min
        raw = p.bias + noise + (0.0 if below else self._element)
        saturated = raw > p.range_max
        force = min(quantize(min(raw, p.range_max), p.resolution), p.range_max)
        return SensorReading(
            force=force,
            saturated=saturated,
            below_range=below,
            valid=not (saturated or below),
            stamp=t,
            fresh=True,
        )
