"""The driver's model with a calibration's non-geometric corrections: both ways, and refused when
no arm could have them."""
import numpy as np
import pytest
import yaml

from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import GeometryFileError, UnreachableError
from swiftpro_ros.kinematics import firmware
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.sim.truth import perturbed_geometry

CORRECTIONS = {"left_encoder_cos_deg": 0.25, "right_encoder_sin_deg": -0.2, "base_encoder_cos2_deg": 0.05,
               "shoulder_compliance_deg": 0.04, "tilt_x_deg": 0.1, "tilt_y_deg": -0.08}


def calibration_file(tmp_path, corrections: dict) -> str:
    path = tmp_path / "calibration.yaml"
    path.write_text(yaml.safe_dump({"mode": 0, "geometry": perturbed_geometry(5).as_dict(),
                                    "corrections": corrections}))
    return str(path)


def test_a_target_sent_through_the_corrected_model_is_where_its_reported_angles_put_the_tool(tmp_path):
    model = ArmModel.from_file(Mode.NORMAL, calibration_file(tmp_path, CORRECTIONS))
    rigid = ArmModel(Mode.NORMAL, perturbed_geometry(5))
    for target in ([200.0, 0.0, 100.0], [150.0, -120.0, 40.0], [100.0, 220.0, 150.0]):
        sent = model.firmware_target(*target)
        readings = np.ravel(firmware.ik(*sent))  # what the encoders read once the arm stands there
        assert model.tool_point(*readings) == pytest.approx(target, abs=1e-6)
        assert np.linalg.norm(rigid.tool_point(*readings) - target) > 0.1  # the corrections mattered


def test_a_calibration_whose_corrections_no_arm_has_is_refused(tmp_path):
    with pytest.raises(GeometryFileError, match="left_encoder_cos_deg"):
        ArmModel.from_file(Mode.NORMAL, calibration_file(tmp_path, {"left_encoder_cos_deg": 25.0}))
    with pytest.raises(GeometryFileError, match="unknown correction"):
        ArmModel.from_file(Mode.NORMAL, calibration_file(tmp_path, {"elbow_wobble_deg": 0.1}))


def test_a_target_that_is_not_a_number_is_refused_as_such(tmp_path):
    for model in (ArmModel(Mode.NORMAL), ArmModel.from_file(Mode.NORMAL, calibration_file(tmp_path, CORRECTIONS))):
        with pytest.raises(UnreachableError, match="not a number"):
            model.firmware_target(float("nan"), 0.0, 100.0)
