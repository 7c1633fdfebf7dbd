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


def region_file(tmp_path, region) -> str:
    path = tmp_path / "calibration.yaml"
    path.write_text(yaml.safe_dump({"mode": 0, "geometry": perturbed_geometry(5).as_dict(),
                                    "calibration": {"sampled_region": region}}))
    return str(path)


def test_the_model_says_when_a_target_lies_beyond_its_calibration_s_sampled_region(tmp_path):
    from swiftpro_ros.kinematics.region import SampledRegion

    # poses recorded with the arm angles around L 40..80, R 20..60 only
    left, right = np.meshgrid(np.arange(40.0, 81.0, 5.0), np.arange(20.0, 61.0, 5.0))
    recorded = np.column_stack([np.full(left.size, 90.0), left.ravel(), right.ravel()])
    model = ArmModel.from_file(Mode.NORMAL, region_file(tmp_path, SampledRegion.of(recorded).to_dict()))
    inside = np.ravel(firmware.fk(90.0, 60.0, 40.0))  # the firmware's point: about the arm angles asked
    beyond = np.ravel(firmware.fk(90.0, 110.0, 30.0))
    assert not model.outside_sampled_region(*inside) and model.outside_sampled_region(*beyond)
    # no region in the file (an older one), or no calibration: nothing to say
    old = ArmModel.from_file(Mode.NORMAL, calibration_file(tmp_path, CORRECTIONS))
    assert old.region is None and not old.outside_sampled_region(*beyond)
    assert not ArmModel(Mode.NORMAL).outside_sampled_region(*beyond)


def test_a_calibration_file_whose_region_is_none_is_refused(tmp_path):
    with pytest.raises(GeometryFileError, match="sampled_region"):
        ArmModel.from_file(Mode.NORMAL, region_file(tmp_path, {"left_deg": [10.0, 20.0]}))


def test_a_target_whose_firmware_point_the_firmware_would_refuse_is_refused_before_sending():
    """A planned pose at the minimum radius (plan row 3 of the quick start's plan): the firmware
    takes its own point, but the calibrated angles for the same tool point (L up by about a degree)
    put the point sent inside the radius, where 3.2.0 answers E22."""
    target = np.ravel(firmware.fk(142.4022, 129.6411, 9.4522))
    assert int(firmware.reach(*target)) == firmware.Reach.OK
    model = ArmModel(Mode.NORMAL, perturbed_geometry(7))
    with pytest.raises(UnreachableError, match="firmware's point .* inside the minimum radius"):
        model.firmware_target(*target)
    assert ArmModel(Mode.NORMAL).firmware_target(*target) == pytest.approx(target)  # uncorrected: as it is
