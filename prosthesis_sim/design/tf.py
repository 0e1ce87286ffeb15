"""``prosthesis design tf``: the linearized stepper transfer function (eq. 3-6) against the nonlinear model.

Prints poles, zeros, natural frequency and damping of the small-signal models about a holding equilibrium
(:mod:`prosthesis_sim.models.linear`: current-driven, with the averaged current loop, voltage-driven with
back-EMF), compares the current-driven one with the nonlinear model's ringing after a 1/32 micro-step and with its
response to a small sinusoidal load torque, and writes a Bode + step-response PNG.

Why the paper's (s - 1) factor is wrong: eq. (4) transforms the product ``(i_A - i_B) theta_{n+1}`` as if the
angle were ``e^t`` (the shift rule ``L{e^t f(t)} = F(s - 1)``); for two unknown signals the transform of a product is
a convolution, not a shift. The factor puts a pole at ``s = +1`` into eq. (6), so the printed transfer function is
unstable (it grows as ``e^t`` for any input) although a held stepper is a stable, lightly damped spring-mass
system. Linearizing about the equilibrium instead, the current is the constant ``I`` and the product becomes
``I * d theta``: the magnet acts as a spring ``K = Km I Nr`` and the poles are ``-D/2J +- j sqrt(K/J - (D/2J)^2)``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--preset", default="nema17_17hs4401", help="motor preset in config/ (default: %(default)s)")
    parser.add_argument("-o", "--output", default="runs/design_tf.png", help="PNG path (default: %(default)s)")
    parser.add_argument("--points", type=int, default=5, help="nonlinear frequency-response points (default 5)")


def _fmt(values: tuple[complex, ...]) -> str:
    if not values:
        return "none"
    return ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" if abs(v.imag) > 1e-9 else f"{v.real:.4g}" for v in values)


PAPER_EXPLANATION = (
    "The paper's eq. (6) carries a factor 1/(s - 1) from eq. (4), which transforms the product (i_A - i_B)*theta\n"
    "as if theta were e^t (shift rule L{e^t f} = F(s - 1)); a product of two unknown signals transforms to a\n"
    "convolution, not a shift. The factor is a pole at s = +1: the printed transfer function is unstable, the\n"
    "held motor is not. About a holding equilibrium the current is the constant I and the product is I*dtheta:\n"
    "the magnet is a spring K = Km*I*Nr, giving J s^2 + D s + K (stable, lightly damped)."
)


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import signal

    from prosthesis_sim.models import linear
    from prosthesis_sim.models.stepper import stepper_preset

    motor, driver = stepper_preset(str(args.preset))
    current = driver.current_limit
    models = {
        "current-driven theta/theta_cmd": linear.current_driven_tf(motor, current),
        "current loop theta/theta_cmd": linear.current_loop_tf(motor, driver),
        "current-driven theta/tau_load": linear.load_tf(motor, current),
        "voltage-driven theta/tau_load": linear.voltage_driven_load_tf(motor, current),
        "paper eq. (6) theta/(iA-iB)": linear.paper_tf(motor),
    }
    print(f"Preset {args.preset}: K = Km*I*Nr + 4*Nr*Td = {linear.magnetic_stiffness(motor, current):.4g} N*m/rad, "
          f"J = {motor.total_inertia:.3g} kg*m^2, D = {motor.viscous_friction:.3g} N*m*s/rad")
    for name, tf in models.items():
        m = linear.modal(tf)
        print(f"{name}:")
        print(f"  poles: {_fmt(m.poles)}")
        print(f"  zeros: {_fmt(m.zeros)}")
        print(f"  natural frequency {m.natural_frequency:.5g} rad/s ({m.natural_frequency / (2 * math.pi):.4g} Hz), "
              f"damping ratio {m.damping_ratio:.4g}, {'stable' if m.stable else 'UNSTABLE'}")
    print()
    print(PAPER_EXPLANATION)

    # nonlinear step (1/32 micro-step) against the linear current-driven model
    t, th, step, t_sw = linear.nonlinear_step_response(motor, driver, duration=0.04)
    wd_nl, zeta_nl = linear.ringing(t, th, start=t_sw + 5 * driver.current_loop_time_constant)
    lin = linear.modal(models["current-driven theta/theta_cmd"])
    wd_lin = lin.natural_frequency * math.sqrt(max(0.0, 1.0 - lin.damping_ratio ** 2))
    print()
    print(f"Nonlinear 1/32 micro-step ringing (Coulomb friction removed): damped frequency {wd_nl:.5g} rad/s "
          f"vs linear {wd_lin:.5g} rad/s ({(wd_nl / wd_lin - 1) * 100:+.3f} %), damping ratio {zeta_nl:.4g} "
          f"vs {lin.damping_ratio:.4g}")

    wn = lin.natural_frequency / (2 * math.pi)
    freqs = list(np.geomspace(wn / 4, wn * 3, max(2, int(args.points))))
    points = linear.nonlinear_frequency_response(motor, driver, freqs)
    w = np.geomspace(wn / 20 * 2 * math.pi, wn * 20 * 2 * math.pi, 400)
    print("Nonlinear theta/tau_load (Coulomb friction removed) against the current-driven linear model:")
    for f, gain, phase in points:
        _, h = signal.freqresp(models["current-driven theta/tau_load"], [2 * math.pi * f])
        print(f"  {f:8.1f} Hz: gain {gain:.4g} rad/(N*m) vs {abs(h[0]):.4g}; phase {math.degrees(phase):7.1f} deg "
              f"vs {math.degrees(float(np.angle(h[0]))):7.1f} deg")

    fig, axes = plt.subplots(3, 1, figsize=(8, 10))
    for name in ("current-driven theta/tau_load", "voltage-driven theta/tau_load"):
        _, h = signal.freqresp(models[name], w)
        axes[0].loglog(w / (2 * math.pi), np.abs(h), label=name)
        axes[1].semilogx(w / (2 * math.pi), np.degrees(np.unwrap(np.angle(h))), label=name)
    axes[0].loglog([p[0] for p in points], [p[1] for p in points], "ko", label="nonlinear model")
    axes[1].semilogx([p[0] for p in points], [math.degrees(p[2]) for p in points], "ko", label="nonlinear model")
    axes[0].set_ylabel("|theta/tau_load| [rad/(N m)]")
    axes[1].set_ylabel("phase [deg]")
    axes[1].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"{args.preset}: linearized about holding, I = {current:g} A")
    tl = np.linspace(0.0, float(t[-1] - t_sw), 800)
    _, yl = signal.step(models["current loop theta/theta_cmd"], T=tl)
    axes[2].plot((t - t_sw) * 1e3, th / step, label="nonlinear (1/32 micro-step)")
    axes[2].plot(tl * 1e3, yl, "--", label="linear, current loop")
    axes[2].set_xlabel("time after the micro-step [ms]")
    axes[2].set_ylabel("theta / step")
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")
    return 0
