"""When a pose is taken, the collection folder, the progress line."""
import numpy as np
import pytest

from swiftpro_calibration.collecting import COLUMNS, CollectionFolder, Reading, Settling, progress_line, settled_reading
from swiftpro_calibration.data import read_csv
from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.recording import load_poses

RNG = np.random.default_rng(3)
ANGLES = np.array([90.0, 60.0, 40.0])
POINT = np.array([200.0, 10.0, 50.0])


def stream(seconds: float, rate_hz: float, value: np.ndarray, noise: float = 0.0, drift_per_s: float = 0.0,
           t0: float = 0.0) -> np.ndarray:
    t = t0 + np.arange(0.0, seconds, 1.0 / rate_hz)
    values = value + noise * RNG.standard_normal((len(t), 3)) + drift_per_s * (t - t0)[:, None]
    return np.column_stack([t, values])


def test_a_still_arm_and_a_noisy_but_settled_tracker_give_the_window_means():
    angles, points = stream(1.0, 20, ANGLES), stream(1.0, 50, POINT, noise=0.02)
    reading = settled_reading(angles, points, since_s=0.0, now_s=1.0)
    assert reading is not None
    assert reading.angles_deg == pytest.approx(ANGLES)
    assert reading.point_mm == pytest.approx(POINT, abs=0.02)


def test_no_reading_before_the_window_has_passed_since_the_move_ended():
    angles, points = stream(0.4, 20, ANGLES), stream(0.4, 50, POINT)
    assert settled_reading(angles, points, since_s=0.0, now_s=0.4) is None


def test_an_arm_still_moving_gives_no_reading():
    angles = stream(1.0, 20, ANGLES, drift_per_s=0.1)  # 0.05 deg across the window
    assert settled_reading(angles, stream(1.0, 50, POINT), 0.0, 1.0) is None


def test_a_tracker_still_drifting_gives_no_reading_even_with_noise():
    points = stream(1.0, 50, POINT, noise=0.02, drift_per_s=0.2)  # 0.05 mm between the halves' middles
    assert settled_reading(stream(1.0, 20, ANGLES), points, 0.0, 1.0) is None


def test_too_few_tracker_points_give_no_reading():
    points = stream(1.0, 4, POINT)
    assert settled_reading(stream(1.0, 20, ANGLES), points, 0.0, 1.0, Settling(min_points=6)) is None


def reading(k: int) -> Reading:
    return Reading(ANGLES + k, POINT + k)


def test_the_folder_is_complete_after_every_pose_and_reopens_where_it_stopped(tmp_path):
    with CollectionFolder(tmp_path / "set", "plan text\n") as folder:
        folder.record(2, reading(2))
        folder.record(0, reading(0))
        assert (tmp_path / "set" / "poses.csv").read_text().splitlines()[0] == ",".join(COLUMNS)
    data = read_csv(tmp_path / "set" / "poses.csv")  # the calibration reads it as it is
    assert data.angles_deg[0] == pytest.approx(ANGLES + 2) and data.points_mm[1] == pytest.approx(POINT)
    assert len(load_poses(tmp_path / "set")) == 2  # the folder stands for its poses.csv
    with CollectionFolder(tmp_path / "set", "plan text\n") as again:
        assert again.done == {0, 2}
        with pytest.raises(CalibrationError, match="recorded already"):
            again.record(2, reading(2))


def test_a_folder_of_another_plan_is_refused(tmp_path):
    CollectionFolder(tmp_path, "plan A\n").close()
    with pytest.raises(CalibrationError, match="another plan"):
        CollectionFolder(tmp_path, "plan B\n")


def test_two_collections_into_one_folder_are_refused(tmp_path):
    with CollectionFolder(tmp_path, "plan\n"):
        with pytest.raises(CalibrationError, match="another collection is writing"):
            CollectionFolder(tmp_path, "plan\n")
    CollectionFolder(tmp_path, "plan\n").close()  # free again once closed


def test_a_damaged_poses_file_is_refused_with_its_name(tmp_path):
    (tmp_path / "poses.csv").write_text(",".join(COLUMNS) + "\n1,2,3\n")
    with pytest.raises(CalibrationError, match="row 2 is damaged"):
        CollectionFolder(tmp_path, "plan\n")
    (tmp_path / "poses.csv").write_text("base_deg,left_deg\n")
    with pytest.raises(CalibrationError, match="not a collection"):
        CollectionFolder(tmp_path, "plan\n")


def test_every_session_gets_a_recording_of_its_own(tmp_path):
    with CollectionFolder(tmp_path, "plan\n") as folder:
        assert folder.new_bag().name == "recording"
        (tmp_path / "recording").mkdir()
        assert folder.new_bag().name == "recording-2"


def test_progress_shows_the_bar_the_count_and_the_time_left_from_this_sessions_pace():
    assert progress_line(0, 80, 3.0, 0, width=10) == "[----------] 0/80 poses, 0:03 elapsed"
    line = progress_line(20, 80, 40.0, 10, width=10)  # 4 s a pose, 60 to go
    assert line == "[##--------] 20/80 poses, 0:40 elapsed, about 4:00 left"
    assert "about 1:06:40 left" in progress_line(1, 1001, 4.0, 1)  # 1000 to go


def test_plan_rows_are_targets_contacts_or_holes_by_the_cells_they_fill(tmp_path):
    from swiftpro_calibration.collecting import read_plan_rows

    path = tmp_path / "plan.csv"
    path.write_text("x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template\n"
                    "200,0,100,,,,\n"
                    "215,40,-60,block,,,\n"
                    ",,,table,16,8,on_table\n")
    kinds = [row.kind for row in read_plan_rows(path)]
    assert kinds == ["point", "contact", "hole"]
    assert "hole (16, 8) mm of template on_table on table" == read_plan_rows(path)[2].describe()
    path.write_text("x_mm,y_mm,z_mm,surface,grid_x_mm,grid_y_mm,template\n,,,table,16,8,\n")
    with pytest.raises(CalibrationError, match="row 2: a row is a target"):
        read_plan_rows(path)
    path.write_text("x_mm,y_mm,z_mm,colour\n1,2,3,red\n")
    with pytest.raises(CalibrationError, match="unknown column"):
        read_plan_rows(path)


def test_contacts_and_holes_are_recorded_with_what_they_touched_and_read_as_setup_data(tmp_path):
    from swiftpro_calibration.collecting import PlanRow

    with CollectionFolder(tmp_path, "plan\n") as folder:
        folder.record(0, Reading(ANGLES, None), PlanRow("contact", np.array([215.0, 40.0, -60.0]), "block"))
        folder.record(1, Reading(ANGLES + 1, None), PlanRow("hole", None, "table", np.array([16.0, 8.0]), "on_table"))
        folder.record(2, reading(2))
    data = read_csv(tmp_path / "poses.csv")
    assert list(data.is_contact) == [True, False, False] and list(data.is_hole) == [False, True, False]
    assert data.template[1] == "on_table" and data.grid_mm[1] == pytest.approx([16.0, 8.0])
    assert data.measurements == 1 + 3 + 3


def test_a_cameras_views_are_recorded_with_their_wrist_and_covariance_and_resume(tmp_path):
    from swiftpro_calibration.collecting import read_plan_rows

    plan = tmp_path / "plan.csv"
    plan.write_text("x_mm,y_mm,z_mm,surface,wrist_deg\n230,0,50,,60\n200,20,-96,table,\n")
    rows = read_plan_rows(plan)
    assert [r.kind for r in rows] == ["view", "contact"] and rows[0].wrist_deg == 60.0
    upper = np.array([0.0016, 0.0, 0.001, 0.0016, 0.0, 0.49])
    with CollectionFolder(tmp_path / "set", "plan\n") as folder:
        folder.record(1, Reading(ANGLES + 1, None), rows[1])
        folder.record(0, Reading(ANGLES, None, (np.array([10.0, -5.0, 480.0]), upper)), rows[0])
    with CollectionFolder(tmp_path / "set", "plan\n") as folder:  # reopened: both rows there
        assert folder.done == {0, 1}
    data = read_csv(tmp_path / "set" / "poses.csv")
    assert list(data.is_view) == [False, True] and list(data.is_contact) == [True, False]
    assert data.view_mm[1] == pytest.approx([10.0, -5.0, 480.0]) and data.wrist_deg[1] == 60.0
    assert data.view_covariance_mm2[1] == pytest.approx(upper)


def test_a_views_picture_time_is_recorded_and_a_collection_from_before_times_resumes(tmp_path):
    from swiftpro_calibration.collecting import COLUMNS, VIEW_CELLS, read_plan_rows

    plan = tmp_path / "plan.csv"
    plan.write_text("x_mm,y_mm,z_mm,surface,wrist_deg\n230,0,50,,60\n240,10,40,,90\n")
    rows = read_plan_rows(plan)
    upper = np.array([0.0016, 0.0, 0.001, 0.0016, 0.0, 0.49])
    seen = np.array([10.0, -5.0, 480.0])
    with CollectionFolder(tmp_path / "set", "plan\n") as folder:
        folder.record(0, Reading(ANGLES, None, (seen, upper), 1_800_000_123.25), rows[0])
    data = read_csv(tmp_path / "set" / "poses.csv")
    assert data.view_stamp_s == pytest.approx([1_800_000_123.25], abs=1e-6)
    # A poses.csv written before the pictures' times were kept: it resumes, and its views have none.
    old = tmp_path / "old"
    old.mkdir()
    (old / "plan.csv").write_text("plan\n")
    header = ",".join(COLUMNS + VIEW_CELLS[:-1])
    cells = ["0", *(f"{a:g}" for a in ANGLES), "", "", "", "", "", "", "", "10", "-5", "480", "60",
             *(f"{v:g}" for v in upper)]
    (old / "poses.csv").write_text(f"{header}\n{','.join(cells)}\n")
    with CollectionFolder(old, "plan\n") as folder:
        folder.record(1, Reading(ANGLES + 1, None, (seen, upper), 1_800_000_130.0), rows[1])
    data = read_csv(old / "poses.csv")
    assert data.is_view.all() and np.isnan(data.view_stamp_s[0]) and data.view_stamp_s[1] == 1_800_000_130.0
    assert data.view_order is None  # one view's time unknown: no order in time


@pytest.mark.parametrize("line", ["230,0,50,table,60", "230,0,50,,200"])
def test_a_view_row_with_a_surface_or_a_wrist_out_of_range_is_refused(tmp_path, line):
    from swiftpro_calibration.collecting import read_plan_rows

    plan = tmp_path / "plan.csv"
    plan.write_text(f"x_mm,y_mm,z_mm,surface,wrist_deg\n{line}\n")
    with pytest.raises(CalibrationError, match="row 2: a view is a target"):
        read_plan_rows(plan)
