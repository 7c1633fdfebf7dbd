"""A camera that moved between its views is refused; one that stood still passes, on arms near and far
from nominal with the simulated arm's unmodelled errors, in any row order."""
from __future__ import annotations

import numpy as np
import pytest

from helpers.calibration import CAMERA_SETUPS, camera_session
from swiftpro_calibration.camera_moved import camera_shift_of, check_camera_still
from swiftpro_calibration.data import PoseData
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pipeline import calibrate
from swiftpro_calibration.solver import FitOptions, fit
from swiftpro_ros.sim.camera_scene import knock
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import drawn

OPTIONS = FitOptions(setups=CAMERA_SETUPS)
KNOCKED_AFTER = 50


@pytest.fixture(scope="module")
def knocked() -> PoseData:
    """Views of an arm off nominal, with its unmodelled errors, the camera knocked by 0.5 mm and
    0.05 deg after the 50th view."""
    return camera_session(perturbed_geometry(4, scale=2.0), seed=4, views=120, contacts=20, errors=drawn(4),
                          moved_after=KNOCKED_AFTER, move=knock(0.5, 0.05, 4))


def shift_of(data: PoseData):
    result = fit(data, OPTIONS)
    return camera_shift_of(data, OPTIONS, result), result


def test_a_camera_knocked_between_views_is_refused_in_one_line_and_nothing_is_written(knocked, tmp_path):
    out = tmp_path / "calibration.yaml"
    with pytest.raises(CalibrationError, match="the camera moved between views") as caught:
        calibrate(knocked, OPTIONS, out, folds=0)
    message = str(caught.value)
    assert "\n" not in message and "take the views again" in message
    assert not out.exists()


def test_the_move_is_found_where_it_was_made(knocked):
    shift, _ = shift_of(knocked)
    lost = KNOCKED_AFTER - int(knocked.is_view[:KNOCKED_AFTER].sum())  # views whose marker was not found
    assert shift.moved and shift.after == KNOCKED_AFTER - lost
    assert 0.2 < np.linalg.norm(shift.mm) < 1.5


@pytest.mark.parametrize("seed, scale", [(3, 0.5), (5, 4.0)])
def test_a_camera_that_stood_still_passes_on_arms_near_and_far_from_nominal(seed, scale):
    data = camera_session(perturbed_geometry(seed, scale=scale), seed=seed, views=120, contacts=20,
                          errors=drawn(seed))
    shift, result = shift_of(data)
    # Far from the line, not just under it: a still camera's verdict must not turn on rounding.
    assert shift.statistic < shift.threshold / 2
    assert check_camera_still(data, OPTIONS, result).startswith("camera still through its")


def test_the_verdict_is_the_same_in_any_row_order(knocked):
    shuffled = knocked.subset(np.random.default_rng(11).permutation(len(knocked)))
    first, _ = shift_of(knocked)
    again, _ = shift_of(shuffled)
    assert again.after == first.after and again.moved and first.moved
    assert again.statistic == pytest.approx(first.statistic, rel=1e-6)


def test_views_without_picture_times_are_not_tested_and_the_report_says_so(knocked):
    untimed = PoseData(*(getattr(knocked, f) for f in ("angles_deg", "points_mm", "surface", "grid_mm", "template",
                                                       "view_mm", "view_covariance_mm2", "wrist_deg")))
    result = fit(untimed, OPTIONS)
    assert "not tested, the views have no picture times" in check_camera_still(untimed, OPTIONS, result)


def test_data_without_views_has_no_camera_to_test():
    data = PoseData(np.array([[90.0, 40.0, 40.0]] * 3), np.zeros((3, 3)))
    assert check_camera_still(data, FitOptions(), None) == ""  # type: ignore[arg-type]  # never looked at
