"""What differs between the firmware generations is the dialect's: its order classes, probe,
kinematics, stop and streaming (how the machine speaks each: ``test_machine.py``, ``test_machine_4x.py``)."""
import numpy as np
import pytest

from swiftpro_ros.kinematics import firmware, firmware_v4
from swiftpro_ros.protocol.dialects import GRBL_4, MARLIN_3, dialect_for


def test_the_version_names_the_dialect():
    assert dialect_for("3.2.0") == MARLIN_3
    assert dialect_for("V4.10.0") == GRBL_4 and dialect_for("4.10.0") == GRBL_4
    with pytest.raises(ValueError, match="unknown firmware generation"):
        dialect_for("9.0")


def test_each_dialect_carries_its_firmware_s_kinematics_and_way_of_stopping():
    assert MARLIN_3.kinematics is firmware and GRBL_4.kinematics is firmware_v4
    # the two generations put one pose at different points: the driver must take the dialect's
    pose = (90.0, 60.0, 30.0)
    assert np.linalg.norm(np.ravel(firmware.fk(*pose)) - np.ravel(firmware_v4.fk(*pose))) > 0.5  # 0.8 mm in z
    assert MARLIN_3.realtime_stop is None and "M2000" not in MARLIN_3.unsupported  # 3.x: M2000, urgent
    assert GRBL_4.realtime_stop == b"\x18" and "M2000" in GRBL_4.unsupported
    assert MARLIN_3.straight_moves and not GRBL_4.straight_moves
    assert GRBL_4.move_replies_at_idle and not MARLIN_3.move_replies_at_idle  # 4.x streams without ids


def test_4x_replies_are_in_order_within_each_class_and_3x_replies_all_in_one():
    assert [GRBL_4.order_class(code) for code in ("P2203", "S2202", "G0", "M2231")] == \
        ["async", "async", "sync", "sync"]
    assert {MARLIN_3.order_class(code) for code in ("P2203", "G0", "M2231")} == {"sync"}


def test_a_probe_is_only_for_a_command_whose_reply_it_can_follow():
    assert MARLIN_3.probe_for("G0") == "M2200" and MARLIN_3.probe_for("P2203") == "M2200"
    assert GRBL_4.probe_for("P2220") == "P2203"
    assert GRBL_4.probe_for("G0") is None  # 4.x holds a move's reply until idle: no query can follow it
