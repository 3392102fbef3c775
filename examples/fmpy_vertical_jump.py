"""Simulate the paper's vertical jump with fmpy (the FMU's default
experiment: the full contact model to 8 s, its repeated jumps included)
and draw the panels of the paper's simulation figure to a PNG. Prints the
first lift-off and landing (located inside a step, not on the grid), the
number of lift-offs and the highest apex.

    cargo run --release -p fmu
    .venv/bin/python examples/fmpy_vertical_jump.py [--fmu PATH] [--out vertical_jump.png]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import simulate_fmu  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=str(ROOT / "target" / "fmu" / "WheelPendulum.fmu"))
    ap.add_argument("--out", default="vertical_jump.png")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step (s)")
    a = ap.parse_args()

    out = ["x", "y", "x_com", "y_com", "psi_dot", "psi_dot_target", "phi_dot", "tau", "I_q", "lambda_2",
           "liftoff_time", "landing_time", "jumps"]
    r = simulate_fmu(a.fmu, start_values={"reference": 1}, step_size=a.step, output_interval=a.step, output=out)
    t = r["time"]
    # Located inside a step, not on the grid; -1 until they happen.
    lift = r["liftoff_time"][-1]
    land = r["landing_time"][-1]
    lift = lift if lift >= 0 else None
    land = land if land >= 0 else None

    fig, ax = plt.subplots(4, 2, figsize=(11, 12), constrained_layout=True)
    panels = [
        ("(a) paths", r["x_com"], r["y_com"], "x (m)", "y (m)", "centre of mass", (r["x"], r["y"], "hoop centre")),
        ("(b) x(t)", t, r["x"], "t (s)", "x (m)", "x", None),
        ("(c) y(t)", t, r["y"], "t (s)", "y (m)", "y", None),
        ("(d) psi_dot", t, r["psi_dot"], "t (s)", "rad/s", "psi_dot", (t, r["psi_dot_target"], "reference")),
        ("(e) phi_dot", t, r["phi_dot"], "t (s)", "rad/s", "phi_dot", None),
        ("(f) tau", t, r["tau"], "t (s)", "N m", "tau", None),
        ("(g) I_q", t, r["I_q"], "t (s)", "A", "I_q", None),
        ("(h) lambda_2", t, r["lambda_2"], "t (s)", "N", "lambda_2", None),
    ]
    for axis, (title, x, y, xl, yl, label, extra) in zip(ax.flat, panels):
        axis.plot(x, y, label=label)
        if extra is not None:
            axis.plot(extra[0], extra[1], "--", label=extra[2])
        if lift is not None and xl == "t (s)":
            axis.axvline(lift, color="grey", lw=0.8, ls=":")
        axis.set(title=title, xlabel=xl, ylabel=yl)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    fmt = lambda v: "none" if v is None else f"{v:.6f} s"  # noqa: E731
    fig.suptitle(f"WheelPendulum vertical jump (fmpy, step {a.step:g} s): first lift-off {fmt(lift)}, "
                 f"first landing {fmt(land)}")
    fig.savefig(a.out, dpi=110)
    body = 2 * 0.076  # the hoop's diameter (the default R)
    print(f"wrote {a.out}: first lift-off {fmt(lift)}, first landing {fmt(land)}, "
          f"{int(r['jumps'][-1])} lift-offs to {t[-1]:.3f} s, highest y {r['y'].max():.4f} m "
          f"({r['y'].max() / body:.3f} body lengths)")


if __name__ == "__main__":
    main()
