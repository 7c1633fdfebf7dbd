"""The figures: every parameter its own line style, whole iterations, targets numbered from 1."""
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.image import imread

from swiftpro_calibration.plots import error_comparison_plot, line_styles, parameter_figure
from swiftpro_calibration.solver import fit


def test_every_identified_parameter_gets_a_style_of_its_own_and_iterations_are_whole(realistic_poses):
    result = fit(realistic_poses.subset(np.arange(200)))
    fig = parameter_figure(result)
    try:
        lines = fig.axes[0].get_lines()
        styles = {(tuple(line.get_color()) if not isinstance(line.get_color(), str) else line.get_color(),
                   line.get_linestyle(), line.get_marker()) for line in lines}
        assert len(lines) == len(result.free) > 10 and len(styles) == len(lines)
        fig.canvas.draw()
        ticks = fig.axes[0].get_xticks()
        assert np.allclose(ticks, np.round(ticks))
    finally:
        plt.close(fig)
    assert len({tuple(sorted(s.items())) for s in map(lambda s: {k: str(v) for k, v in s.items()},
                                                        line_styles(60))}) == 60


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
