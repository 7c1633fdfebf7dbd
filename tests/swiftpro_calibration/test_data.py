import numpy as np
import pytest

from swiftpro_calibration.data import PoseData, read_csv
from swiftpro_calibration.errors import CalibrationError


def write(tmp_path, text: str):
    path = tmp_path / "poses.csv"
    path.write_text(text)
    return path


def test_csv_round_trip_in_degrees_and_millimetres(tmp_path):
    data = PoseData(np.array([[90.0, 45.0, 30.0], [60.0, 50.0, 20.0]]), np.array([[200.0, 0, 100], [150, 80, 90]]))
    loaded = read_csv(write(tmp_path, data.to_csv()))
    assert np.allclose(loaded.angles_deg, data.angles_deg) and np.allclose(loaded.points_mm, data.points_mm)


def test_radians_and_metres_are_converted(tmp_path):
    loaded = read_csv(write(tmp_path, "base_rad,left_rad,right_rad,x_m,y_m,z_m\n1.5707963,0.5,0.25,0.2,0.01,0.1\n"))
    assert loaded.angles_deg[0] == pytest.approx([90.0, np.degrees(0.5), np.degrees(0.25)], abs=1e-5)
    assert loaded.points_mm[0] == pytest.approx([200.0, 10.0, 100.0])


@pytest.mark.parametrize("text, message", [
    ("a,b,c\n1,2,3\n", "no angle columns; expected base_deg,left_deg,right_deg or base_rad,left_rad,right_rad"),
    ("base_deg,left_deg,right_deg\n90,40,30\n", "no point columns"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,40,nan,200,0,100\n", "row 2: NaN"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,40,30,200,0,100\n90,40,30,201,0,100\n",
     "same pose appears 2 times"),
    ("base_deg,left_deg,right_deg,x_m,y_m,z_m\n90,40,30,200,0,100\n", "look like millimetres"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,40,30,0.2,0.0,0.1\n", "look like metres"),
    ("base_rad,left_rad,right_rad,x_mm,y_mm,z_mm\n90,40,30,200,0,100\n", "look like degrees"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,40,30,200,0\n", "row 2: 5 values for 6 columns"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n90,40,abc,200,0,100\n", "row 2: a value is not a number"),
    ("base_deg,left_deg,right_deg,x_mm,y_mm,z_mm\n", "has a header but no poses"),
    ("base_deg,left_deg,right_deg,base_rad,left_rad,right_rad,x_mm,y_mm,z_mm\n1,2,3,4,5,6,7,8,9\n", "given twice"),
])
def test_bad_csv_is_refused_with_a_one_line_reason(tmp_path, text, message):
    with pytest.raises(CalibrationError, match=message):
        read_csv(write(tmp_path, text))


def test_missing_file_is_said_plainly(tmp_path):
    with pytest.raises(CalibrationError, match="cannot read .*absent.csv"):
        read_csv(tmp_path / "absent.csv")


def test_joined_pose_data_keep_each_poses_columns_and_leave_the_others_empty():
    points = PoseData(np.array([[90.0, 60.0, 40.0]]), np.array([[200.0, 0.0, 10.0]]))
    holes = PoseData(np.array([[80.0, 50.0, 30.0], [100.0, 55.0, 35.0]]), None, ("table", "block"),
                     np.array([[8.0, 16.0], [np.nan, np.nan]]), ("plate", ""))
    both = points.joined(holes)
    assert len(both) == 3 and both.angles_deg[2, 0] == 100.0
    assert both.is_point.tolist() == [True, False, False]
    assert both.is_hole.tolist() == [False, True, False] and both.is_contact.tolist() == [False, False, True]
    assert both.surface == ("", "table", "block") and both.template == ("", "plate", "")
    assert np.isnan(both.grid_mm[0]).all() and both.grid_mm[1].tolist() == [8.0, 16.0]
