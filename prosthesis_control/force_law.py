"""The squeeze force law: a stiffness-normalised integral law on the motor target angle.

The stepper is position-commanded and the drive rod, finger and object form a spring in series, so near
a grasp the measured normal force is ``F ≈ k_eff·(θ − θ_contact)`` seen through a sensor lag, with
``k_eff`` [N/rad of motor angle] unknown and ranging over more than a decade (about 5 to 100 N/rad).

The law moves the target angle at

    dθ_cmd/dt = clip(g · (F_target − F) / k̂, −v_max, v_max)                                  (law)

so the loop gain is ``g·k_eff/k̂``: with ``k̂ ≈ k_eff`` the force loop is a first-order lag ``1/(s/g + 1)``
in series with the sensor lag ``τ``, whose characteristic polynomial ``τ s² + s + g`` has damping
``ζ = 1/(2·sqrt(g·τ))``. ``g = 30 1/s`` and ``τ ≤ 7 ms`` (sensor lag plus one step of transport) give
``ζ ≥ 1.09``: no overshoot, and still ``ζ ≈ 0.9`` (< 1 % overshoot) if ``k̂`` underestimates ``k_eff``
by 1.5 (a Hunt–Crossley contact with exponent 1.5 seen through a secant). The law integrates in the
target angle itself, so rate saturation cannot wind up an integrator.

``k̂`` is a conservative secant estimate (:class:`StiffnessEstimator`): the force change since an
anchor point divided by the motor-angle change passed through the same first-order lag the sensor
applies, plus a noise margin in the numerator so that small motions overestimate (never underestimate)
the stiffness; it starts at a stiff prior and relaxes towards the truth as the squeeze gathers travel.
"""

from __future__ import annotations

import math


def squeeze_rate(force_error: float, stiffness: float, gain: float, max_speed: float) -> float:
    """Motor-target rate [rad/s] of the normalised integral law (module docstring, eq. "law").

    ``force_error`` = target − measured [N], ``stiffness`` = k̂ [N/rad], ``gain`` = g [1/s],
    ``max_speed`` = v_max [rad/s].
    """
    rate = gain * force_error / stiffness
    if rate > max_speed:
        return max_speed
    if rate < -max_speed:
        return -max_speed
    return rate


def back_off_angle(motor_angle: float, force: float, force_target: float, stiffness: float) -> float:
    """Target angle [rad] that removes the force excess at once: ``θ − (F − F_target)/k̂`` (over-force)."""
    return motor_angle - max(0.0, force - force_target) / stiffness


class StiffnessEstimator:
    """Conservative secant estimate of the effective grasp stiffness ``k_eff`` [N/rad of motor angle].

    ``track`` is called every step with the measured motor angle and keeps ``lagged_angle``, the angle
    passed through a first-order lag of time constant ``sensor_lag`` (backward Euler, stable for any dt),
    so that it lines up in time with the lagged force measurement. ``anchor`` stores a reference point;
    ``update`` returns

        k̂ = clamp((|F − F_ref| + force_margin) / |θ_lag − θ_lag,ref|, stiffness_min, cap)

    which is ``cap`` until the motor has moved and tends to ``k_eff`` as travel grows. A wrong
    ``sensor_lag`` shifts the lagged angle by ``(sensor_lag − τ_true)·speed``: with the anchor taken while
    closing fast and the estimate read at rest, a too-large value underestimates ``k_eff`` (more loop
    gain), a too-small one overestimates it; the middle of the expected lag range balances the two.
    """

    __slots__ = (
        "_cap",
        "_estimate",
        "_ref_angle",
        "_ref_force",
        "force_margin",
        "lagged_angle",
        "sensor_lag",
        "stiffness_min",
        "stiffness_prior",
    )

    def __init__(
        self,
        sensor_lag: float,
        stiffness_min: float,
        stiffness_prior: float,
        force_margin: float,
    ) -> None:
        self.sensor_lag = sensor_lag
        self.stiffness_min = stiffness_min
        self.stiffness_prior = stiffness_prior
        self.force_margin = force_margin
        self.lagged_angle = 0.0
        self._ref_angle = 0.0
        self._ref_force = 0.0
        self._cap = stiffness_prior
        self._estimate = stiffness_prior

    @property
    def estimate(self) -> float:
        """The latest k̂ [N/rad]."""
        return self._estimate

    def reset(self, motor_angle: float) -> None:
        """Start the lag filter at ``motor_angle`` [rad] and the estimate at the prior."""
        self.lagged_angle = motor_angle
        self._ref_angle = motor_angle
        self._ref_force = 0.0
        self._cap = self.stiffness_prior
        self._estimate = self.stiffness_prior

    def track(self, motor_angle: float, dt: float) -> None:
        """Advance the first-order lag of the motor angle by ``dt`` [s]."""
        if dt > 0.0:
            self.lagged_angle += (motor_angle - self.lagged_angle) * (dt / (self.sensor_lag + dt))

    def anchor(self, force: float) -> None:
        """Take the present (lagged angle, force [N]) as the secant's reference; restart from the prior."""
        self._ref_angle = self.lagged_angle
        self._ref_force = force
        self._cap = self.stiffness_prior
        self._estimate = self.stiffness_prior

    def update(self, force: float) -> float:
        """New k̂ [N/rad] from the latest measured force [N] (see the class docstring)."""
        span = abs(self.lagged_angle - self._ref_angle)
        numerator = abs(force - self._ref_force) + self.force_margin
        if span * self._cap > numerator:
            k = numerator / span
            self._estimate = k if k > self.stiffness_min else self.stiffness_min
        else:
            self._estimate = self._cap
        if not math.isfinite(self._estimate):
            self._estimate = self._cap
        return self._estimate
