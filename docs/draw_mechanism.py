"""Draw docs/mechanism.png: the four loops of the vector-loop model at one pose, from the model itself.

Run: .venv/bin/python docs/draw_mechanism.py
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swiftpro_ros.kinematics import vector_loop  # noqa: E402
from swiftpro_ros.kinematics.geometry import CRANK_ZERO_DEG, Geometry  # noqa: E402

DEG = np.pi / 180


def unit(a: float) -> np.ndarray:
    return np.array([np.cos(a), np.sin(a)])


def main() -> None:
    g = Geometry.nominal()
    left, right = 55.0, 35.0
    sol = vector_loop.solve(g, 90.0, left, right)
    d = {k: v[0] for k, v in sol.dependent.items()}
    shoulder = np.array([g["shoulder_forward_mm"], g["shoulder_height_mm"]])
    elbow = shoulder + g["lower_arm_mm"] * unit(left * DEG)
    wrist = sol.wrist[0]
    motor2 = shoulder + [g["right_axis_forward_mm"], g["right_axis_up_mm"]]
    crank = motor2 + g["crank_mm"] * unit((CRANK_ZERO_DEG - right) * DEG)
    lever = elbow - g["lever_mm"] * unit(d["upper_arm"] + g["lever_bend_deg"] * DEG)
    ground = shoulder + [g["ground_link_forward_mm"], g["ground_link_up_mm"]]
    plate_rear = elbow + g["plate_rear_mm"] * unit(d["plate"])
    plate_front = elbow + g["plate_front_mm"] * unit(d["plate"] + g["plate_angle_deg"] * DEG)
    eff_pivot = wrist + g["effector_forward_mm"] * unit(d["effector_tilt"]) + g["effector_up_mm"] * unit(
        d["effector_tilt"] + np.pi / 2)
    tool = np.array([sol.tool[0, 0], sol.tool[0, 2]])

    fig, ax = plt.subplots(figsize=(9, 7))

    def seg(a, b, label, color, lw=3, ls="-", at=0.5, offset=(6, 6)):
        ax.plot([a[0], b[0]], [a[1], b[1]], color=color, lw=lw, ls=ls, solid_capstyle="round")
        spot = (1 - at) * np.asarray(a) + at * np.asarray(b)
        ax.annotate(label, spot, textcoords="offset points", xytext=offset, fontsize=8, color=color)

    seg(shoulder, elbow, "lower arm b4", "tab:blue")
    seg(elbow, wrist, "upper arm b3", "tab:blue")
    seg(motor2, crank, "crank b7", "tab:orange", offset=(-20, 18))
    seg(crank, lever, "connecting rod b6", "tab:orange", lw=2, at=0.4, offset=(8, -8))
    seg(elbow, lever, "lever b5 (bend delta)", "tab:orange", offset=(-60, -22))
    seg(shoulder, ground, "ground link b17,b18", "tab:green", offset=(-40, -22))
    seg(ground, plate_rear, "rear rod b16", "tab:green", lw=2, at=0.6, offset=(-75, 4))
    seg(elbow, plate_rear, "plate b15", "tab:green", offset=(-30, 14))
    seg(elbow, plate_front, "plate b10 (alpha)", "tab:red", offset=(4, 10))
    seg(plate_front, eff_pivot, "front rod b11", "tab:red", lw=2)
    seg(wrist, eff_pivot, "effector b12,b13", "tab:red")
    seg(wrist, tool, "tool offset", "tab:purple", lw=2, ls="--")
    seg([0, 0], shoulder, "base axis -> shoulder (x0, y0)", "grey", lw=1, ls=":")
    for p, name in [(shoulder, "shoulder O"), (elbow, "elbow E"), (wrist, "wrist P"), (tool, "tool T")]:
        ax.plot(*p, "ko", ms=5)
        ax.annotate(name, p, textcoords="offset points", xytext=(-10, -14), fontsize=9)
    ax.axvline(0, color="grey", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("forward from the base axis (mm)")
    ax.set_ylabel("height, firmware z (mm)")
    ax.set_title(f"Vector-loop model in the arm plane (nominal, L = {left} deg, R = {right} deg)\n"
                 "loop 1: blue; loop 2: orange; loop 4: green; loop 3: red")
    ax.grid(alpha=0.3)
    out = Path(__file__).with_name("mechanism.png")
    fig.savefig(out, dpi=110, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
