"""The figures: parameters as deviations from nominal, one panel per unit, each its own style, the
runs of a restarted fit marked; the accuracy map in the arm's angles with the held-out error on its
scale; targets numbered from 1."""
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.image import imread

from swiftpro_calibration import plots
from swiftpro_calibration.accuracy import predicted_accuracy
from swiftpro_calibration.plots import accuracy_plot, error_comparison_plot, line_styles, parameter_figure
from swiftpro_calibration.solver import FitStage, fit
from swiftpro_ros.kinematics import geometry


def _style(line) -> tuple:
    colour = line.get_color()
    return (tuple(colour) if not isinstance(colour, str) else colour, line.get_linestyle(), line.get_marker())


def test_each_parameter_is_drawn_as_its_deviation_from_nominal_in_the_panel_of_its_unit(realistic_poses):
    result = fit(realistic_poses.subset(np.arange(200)))
    fig = parameter_figure(result)
    try:
        panels = fig.axes
        assert [ax.get_ylabel() for ax in panels] == ["deviation from nominal (mm)", "deviation from nominal (deg)"]
        drawn = {line.get_label(): line for ax in panels for line in ax.get_lines()}
        assert set(drawn) == set(result.free) and len(result.free) > 10
        for ax in panels:  # every line of a panel its own style
            lines = ax.get_lines()
            assert len({_style(line) for line in lines}) == len(lines)
        for name in result.free:  # in its unit's panel, from nominal: the fit starts there
            unit = "mm" if name.endswith("_mm") else "deg"
            assert drawn[name] in panels[0 if unit == "mm" else 1].get_lines()
            assert drawn[name].get_ydata()[0] == pytest.approx(0.0, abs=1e-9)
            final = result.values[name] - geometry.nominal_values()[name]
            assert drawn[name].get_ydata()[-1] == pytest.approx(final, abs=1e-9)
        fig.canvas.draw()
        ticks = panels[-1].get_xticks()
        assert np.allclose(ticks, np.round(ticks))
        assert len(drawn[result.free[0]].get_xdata()) == result.iterations + 1
    finally:
        plt.close(fig)
    assert len({tuple(sorted(s.items())) for s in map(lambda s: {k: str(v) for k, v in s.items()},
                                                        line_styles(60))}) == 60


def test_a_fit_restarted_with_fewer_terms_is_drawn_run_after_run_with_the_restart_marked(realistic_poses):
    result = fit(realistic_poses.subset(np.arange(120)))
    runs = (FitStage("every candidate term", result.names, result.history),
            FitStage("the chosen terms", result.names, result.history))
    twice = replace(result, stages=runs, iterations=2 * result.iterations)
    fig = parameter_figure(twice)
    try:
        restarts = [line for line in fig.axes[0].get_lines() if line.get_linestyle() == "--"
                    and len(set(line.get_xdata())) == 1]
        assert [line.get_xdata()[0] for line in restarts] == [result.iterations]
        assert any("restart: the chosen terms" in text.get_text() for text in fig.axes[0].texts)
        drawn = [line for line in fig.axes[0].get_lines() if line not in restarts]
        assert max(line.get_xdata().max() for line in drawn) == 2 * result.iterations  # the second run after
        assert len(drawn) == 2 * sum(name.endswith("_mm") for name in result.free)  # every parameter, each run
        assert f"{2 * result.iterations} in all, 2 runs" in fig.axes[-1].get_xlabel()
    finally:
        plt.close(fig)


def test_the_accuracy_map_is_drawn_in_the_arm_s_angles_with_the_held_out_error_on_its_scale(realistic_poses,
                                                                                           tmp_path, monkeypatch):
    data = realistic_poses.subset(np.arange(60))
    accuracy = predicted_accuracy(fit(data), data.angles_deg)
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    accuracy_plot(accuracy, data.angles_deg, tmp_path / "a.png", held_out_mm=0.25)
    fig = figures[0]
    try:
        angles, plane, bar = fig.axes
        assert "L" in angles.get_xlabel() and "R" in angles.get_ylabel() and "reach" in plane.get_xlabel()
        assert bar.get_ylim()[1] > 0.25  # the scale reaches the held-out error ...
        assert [line.get_ydata()[0] for line in bar.get_lines()] == [0.25]  # ... which it marks
        assert "held-out error, RMS 0.250 mm" in bar.get_ylabel()
    finally:
        plt.close(fig)


def test_the_error_plot_numbers_targets_as_the_report_does(tmp_path, monkeypatch):
    seen = {}
    original = plt.Axes.set_xticks

    def remember(self, ticks, *args, **kwargs):
        seen["ticks"] = list(ticks)
        return original(self, ticks, *args, **kwargs)

    monkeypatch.setattr(plt.Axes, "set_xticks", remember)
    path = error_comparison_plot(np.array([1.0, 2.0, 1.5]), np.array([0.1, 0.2, 0.1]), tmp_path / "e.png")
    assert seen["ticks"] == [1, 2, 3]
    assert imread(path).shape[0] > 100
