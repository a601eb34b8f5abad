"""The minimum-time slew of the default arm: optimal joint torques and the tip's path.

    python python/examples/plot_optimum.py --out optimum.png
    python python/examples/plot_optimum.py --robot arm.toml --steps 60 --knots 9 --out quick.png

Writes a PNG (matplotlib's Agg backend: no display needed).
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import flexslew  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", help="robot file (default: the embedded Sandia arm)")
    p.add_argument("--steps", type=int, help="Newmark steps (default: the library's)")
    p.add_argument("--knots", type=int, help="knots per joint (default: the library's)")
    p.add_argument("--path-rms", type=float, help="path tolerance, RMS, m (default 1e-3)")
    p.add_argument("--rest", help="modal (default), joints or exact")
    p.add_argument("--out", default="optimum.png", help="PNG file to write")
    a = p.parse_args()

    robot = flexslew.Robot.from_toml(a.robot) if a.robot else flexslew.Robot.default()
    result = flexslew.optimize(robot, steps=a.steps, knots=a.knots, path_rms=a.path_rms, rest=a.rest)
    tr = result.trajectory
    t = tr["t"]
    tau_max = robot.torque_max
    m = robot.maneuver

    fig, (ax_tau, ax_path) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [3, 2]})
    ax_tau.plot(t, tr["tau1"], color="#0072B2", label="hub τ₁")
    ax_tau.plot(t, tr["tau2"], color="#D55E00", label="elbow τ₂")
    for lim, c in zip(tau_max, ["#0072B2", "#D55E00"]):
        ax_tau.axhline(lim, color=c, ls=":", lw=1)
        ax_tau.axhline(-lim, color=c, ls=":", lw=1)
    ax_tau.set_xlabel("t [s]")
    ax_tau.set_ylabel("torque [N·m]")
    ax_tau.set_title(f"optimal torques: t_f = {result.t_f:.4f} s (rigid bound {result.rigid_bound_t_f:.4f} s)")
    ax_tau.legend()
    ax_tau.grid(alpha=0.3)

    (xa, ya), (xb, yb) = m["start"], m["end"]
    ax_path.plot([xa, xb], [ya, yb], color="#6E6E6E", ls="--", label="line AB")
    ax_path.plot(tr["tip_x"], tr["tip_y"], color="#009E73", label="tip (design model)")
    ax_path.plot([xa], [ya], "o", color="#0072B2", label="A")
    ax_path.plot([xb], [yb], "s", color="#D55E00", label="B")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("x [m]")
    ax_path.set_ylabel("y [m]")
    ax_path.set_title(f"tip path: RMS {1e3 * result.path_rms_m:.2f} mm from the line")
    ax_path.legend(loc="best")
    ax_path.grid(alpha=0.3)

    fig.suptitle(f"{robot.name}: {result.status}")
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"{a.out}: t_f = {result.t_f:.4f} s, {result.status}")


if __name__ == "__main__":
    main()
