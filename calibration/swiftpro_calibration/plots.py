"""PNG figures of a fit: residuals per pose before and after (thesis Fig. 22), parameters per
iteration (Fig. 23)."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from swiftpro_calibration.accuracy import Accuracy  # noqa: E402
from swiftpro_calibration.solver import FitResult  # noqa: E402
from swiftpro_ros.files import write_atomic  # noqa: E402
from swiftpro_ros.kinematics import firmware  # noqa: E402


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


def parameter_figure(result: FitResult):
    history = np.array(result.history)
    columns = [result.names.index(n) for n in result.free]
    change = history[:, columns] - history[0, columns]
    fig, ax = plt.subplots(figsize=(9, 6))
    for k, (name, style) in enumerate(zip(result.free, line_styles(len(result.free)))):
        ax.plot(np.arange(len(history)), change[:, k], label=name, **style)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # iterations are whole
    ax.set_xlabel("iteration")
    ax.set_ylabel("change from the start (mm or deg)")
    ax.set_title("Identified parameters per iteration")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


def parameter_plot(result: FitResult, path: Path) -> Path:
    return _save(parameter_figure(result), path)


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


def accuracy_plot(accuracy: Accuracy, recorded_deg: np.ndarray, path: Path) -> Path:
    """The predicted tool-position uncertainty over the reachable workspace, in the arm's plane
    (reach from the base axis, height), with the recorded poses and the extrapolated region."""
    def plane(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, z = firmware.fk(*angles.T)
        return np.hypot(x, y), z

    fig, ax = plt.subplots(figsize=(8, 6))
    reach, height = plane(accuracy.workspace_poses)
    shown = ax.scatter(reach, height, c=accuracy.workspace_mm, s=18, cmap="viridis")
    fig.colorbar(shown, ax=ax, label="predicted 1-sigma tool-position uncertainty (mm)")
    outside = accuracy.outside
    ax.scatter(reach[outside], height[outside], s=40, facecolors="none", edgecolors="tab:red", linewidths=0.6,
               label="extrapolated (outside the sampled region)")
    r_reach, r_height = plane(recorded_deg)
    ax.plot(r_reach, r_height, "k+", ms=5, label="recorded poses")
    ax.set_xlabel("reach from the base axis (mm)")
    ax.set_ylabel("height (mm)")
    ax.set_title("Where to trust the calibration: predicted accuracy over the reachable workspace")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)
