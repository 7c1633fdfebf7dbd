"""PNG figures of a fit: residuals per pose before and after (thesis Fig. 22), parameters per
iteration (Fig. 23), the predicted accuracy over the workspace."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from swiftpro_calibration.accuracy import Accuracy  # noqa: E402
from swiftpro_calibration.solver import FitResult, FitStage  # noqa: E402
from swiftpro_ros.files import write_atomic  # noqa: E402
from swiftpro_ros.kinematics import firmware, geometry  # noqa: E402
from swiftpro_ros.kinematics.corrections import CORRECTION_NAMES  # noqa: E402
from swiftpro_ros.kinematics.firmware import Mode  # noqa: E402
from swiftpro_ros.kinematics.region import EXTRAPOLATION_DEG  # noqa: E402


def _save(fig, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return write_atomic(path, buffer.getvalue())


def residual_plot(result: FitResult, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    index = np.arange(len(result.residual_norms_before))
    axes[0].plot(index, result.residual_norms_before, ".", ms=3, color="tab:red")
    axes[0].set_ylabel("before (mm)")
    axes[0].set_title("Position residual per pose: nominal model (top), calibrated model (bottom)")
    axes[1].plot(index, result.residual_norms_after, ".", ms=3, color="tab:green")
    axes[1].set_ylabel("after (mm)")
    axes[1].set_xlabel("pose")
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, path)


def line_styles(count: int) -> list[dict]:
    """``count`` distinct (colour, line style, marker) combinations: ten colours alone repeat."""
    colours = plt.get_cmap("tab20").colors  # type: ignore[attr-defined]  # tab20 is a ListedColormap (stub: Colormap)
    dashes = ["-", "--", ":", "-."]
    markers = [".", "x", "+", "^"]
    return [{"color": colours[k % len(colours)], "linestyle": dashes[(k // len(colours)) % len(dashes)],
             "marker": markers[(k // (len(colours) * len(dashes))) % len(markers)]} for k in range(count)]


def _stages(result: FitResult) -> tuple[FitStage, ...]:
    return result.stages or (FitStage("the fit", result.names, result.history),)


def _unit(name: str) -> str:
    return "mm" if name.endswith("_mm") else "deg" if name.endswith("_deg") else "other"


def parameter_figure(result: FitResult, mode: Mode = Mode.NORMAL) -> Figure:
    """Each identified parameter's deviation from nominal per iteration, one panel per unit, every
    run of the fit (a restart with fewer terms) after the one before and marked. Geometry from its
    nominal value, a correction term from 0 (nominal: none); a tracker frame's or a setup's
    unknown, which has no nominal, from its value where the fit started."""
    stages = _stages(result)
    nominal: dict[str, float] = {**geometry.nominal_values(mode), **dict.fromkeys(CORRECTION_NAMES, 0.0)}
    first = stages[0]
    for name in result.free:  # no nominal: from where the first run that has it started
        if name not in nominal:
            owner = next((stage for stage in stages if name in stage.names), first)
            nominal[name] = float(owner.history[0][owner.names.index(name)])
    units = [u for u in ("mm", "deg", "other") if any(_unit(n) == u for n in result.free)]
    fig, axes = plt.subplots(len(units), 1, figsize=(10, 3.4 * len(units) + 0.8), sharex=True, squeeze=False)
    panels = {unit: ax for unit, ax in zip(units, axes[:, 0])}
    styles = {unit: dict(zip([n for n in result.free if _unit(n) == unit],
                             line_styles(sum(_unit(n) == unit for n in result.free)))) for unit in units}
    offset = 0
    for k, stage in enumerate(stages):
        history = np.array(stage.history)
        steps = np.arange(offset, offset + len(history))
        for name in [n for n in result.free if n in stage.names]:
            unit = _unit(name)
            deviation = history[:, stage.names.index(name)] - nominal[name]
            panels[unit].plot(steps, deviation, label=name if k == 0 or name not in first.names else None,
                              ms=3, **styles[unit][name])
        if k > 0:
            for ax in panels.values():
                ax.axvline(offset, color="0.3", linestyle="--", linewidth=1.0)
            panels[units[0]].annotate(f"restart: {stage.label}", (offset, 1.0), xycoords=("data", "axes fraction"),
                                      xytext=(4, -12), textcoords="offset points", fontsize=8, color="0.3")
        offset += len(history) - 1
    labels = {"mm": "deviation from nominal (mm)", "deg": "deviation from nominal (deg)", "other": "deviation"}
    for unit, ax in panels.items():
        ax.set_ylabel(labels[unit])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="center left", bbox_to_anchor=(1.01, 0.5))
    last = axes[-1, 0]
    last.xaxis.set_major_locator(MaxNLocator(integer=True))  # iterations are whole
    last.set_xlabel(f"iteration ({result.iterations} in all" + (f", {len(stages)} runs" if len(stages) > 1 else "")
                    + (", converged)" if result.converged else ", NOT converged)"))
    axes[0, 0].set_title("Identified parameters per iteration: deviation from nominal")
    return fig


def parameter_plot(result: FitResult, path: Path, mode: Mode = Mode.NORMAL) -> Path:
    return _save(parameter_figure(result, mode), path)


def error_comparison_plot(before_mm: np.ndarray, after_mm: np.ndarray, path: Path,
                          title: str = "Tool position error at test targets") -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    index = np.arange(1, len(before_mm) + 1)  # numbered as the report numbers them
    ax.bar(index - 0.2, before_mm, 0.4, label=f"before (RMS {np.sqrt(np.mean(before_mm ** 2)):.2f} mm)",
           color="tab:red")
    ax.bar(index + 0.2, after_mm, 0.4, label=f"after (RMS {np.sqrt(np.mean(after_mm ** 2)):.3f} mm)",
           color="tab:green")
    ax.set_xticks(index)
    ax.set_xlabel("test target")
    ax.set_ylabel("|tool - target| (mm)")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, path)


def accuracy_plot(accuracy: Accuracy, recorded_deg: np.ndarray, path: Path, held_out_mm: float | None = None) -> Path:
    """The predicted tool-position uncertainty over the reachable workspace, in the arm's own plane:
    its arm angles (L, R), where the sampled region is drawn (a pose is in it within the recorded
    poses' span and ``EXTRAPOLATION_DEG`` of one of them; the base angle turns the plane as a whole
    and does not count), and the same poses where the tool is in that plane (reach from the base
    axis, height). Each point is the worst over the base angles. The colour scale runs from 0 to the
    held-out error (when known), which its bar marks: the prediction is read against it."""
    arm = np.round(accuracy.workspace_poses[:, 1:], 6)
    cells, index = np.unique(arm, axis=0, return_inverse=True)
    index = np.ravel(index)
    worst = np.zeros(len(cells))
    np.maximum.at(worst, index, accuracy.workspace_mm)
    outside = np.zeros(len(cells), dtype=bool)
    outside[index[accuracy.outside]] = True

    def tool_plane(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = firmware.fk(np.zeros_like(left), left, right)
        return np.hypot(x, y), z

    held = float(held_out_mm) if held_out_mm is not None and np.isfinite(held_out_mm) else None
    top = 1.15 * max(float(np.max(worst)), held or 0.0)
    fig, (angles, plane) = plt.subplots(1, 2, figsize=(13, 5.5))
    views = ((angles, (cells[:, 0], cells[:, 1]), (recorded_deg[:, 1], recorded_deg[:, 2])),
             (plane, tool_plane(cells[:, 0], cells[:, 1]), tool_plane(recorded_deg[:, 1], recorded_deg[:, 2])))
    for ax, (u, v), (ru, rv) in views:
        ax.scatter(u, v, c=worst, s=18, cmap="viridis", vmin=0.0, vmax=top)
        ax.scatter(u[outside], v[outside], s=40, facecolors="none", edgecolors="tab:red", linewidths=0.6,
                   label=f"extrapolated (beyond {EXTRAPOLATION_DEG:g} deg of every recorded pose's L, R, or their "
                         "span)")
        ax.plot(ru, rv, "k+", ms=5, label="recorded poses")
        ax.grid(alpha=0.3)
    angles.set_xlabel("left (shoulder) angle L (deg)")
    angles.set_ylabel("right (elbow) angle R (deg)")
    angles.set_title("the arm's angles: where the sampled region is decided", fontsize=10)
    plane.set_xlabel("reach from the base axis (mm)")
    plane.set_ylabel("height (mm)")
    plane.set_title("the same poses: the tool in the arm's plane", fontsize=10)
    angles.legend(loc="upper center", bbox_to_anchor=(1.05, -0.12), fontsize=8, ncol=2)
    label = "predicted 1-sigma tool-position uncertainty, worst over the base angles (mm)"
    if held is not None:
        label += f"\nred line: the held-out error, RMS {held:.3f} mm"
    bar = fig.colorbar(ScalarMappable(Normalize(0.0, top), "viridis"), ax=[angles, plane], label=label)
    if held is not None:
        bar.ax.axhline(held, color="tab:red", linewidth=2.5)
    fig.suptitle("Where to trust the calibration: predicted accuracy over the reachable workspace")
    return _save(fig, path)
