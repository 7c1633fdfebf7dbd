"""The firmware's reach rules (3.2.0), checked against its source's formulas written out here."""
import math

import numpy as np
import pytest

from swiftpro_ros.kinematics import firmware


def _firmware_radius_refuses(x: float, y: float, z: float, height: float, front: float) -> bool:
    """inverse_kinematics (3.2.0, Marlin_main.cpp) as its source reads, one target at a time: the
    mode's height offset is added to z first, the front offset taken off the radius."""
    wrist_z = z + height
    if wrist_z > 111.70:
        inner = 158.8 ** 2 - (215.87 - wrist_z) ** 2
        r = math.sqrt(inner) - 33.26 - 44.5 if inner >= 0 else math.nan
    else:
        inner = 225.0 ** 2 - (wrist_z + 20.88) ** 2
        r = math.sqrt(inner) - 97.45 - 44.5 if inner >= 0 else math.nan
    return not math.isnan(r) and math.hypot(x, y) - front < r


@pytest.mark.parametrize("mode", list(firmware.Mode))
def test_min_radius_rule_equals_the_firmware_formula_on_a_grid_over_the_workspace(mode):
    offset = firmware.MODE_OFFSETS[mode]
    xs, ys, zs = np.meshgrid(np.linspace(0.5, 360, 48), np.linspace(-360, 360, 49), np.linspace(-150, 250, 41))
    xs, ys, zs = xs.ravel(), ys.ravel(), zs.ravel()
    codes = firmware.reach(xs, ys, zs, mode)
    joints_ok = firmware.joint_reach(*firmware.ik(xs, ys, zs, mode)) == firmware.Reach.OK
    expected = np.array([_firmware_radius_refuses(x, y, z, offset.height_mm, offset.front_mm)
                         for x, y, z in zip(xs, ys, zs)])
    assert expected[joints_ok].any()  # the grid does reach into the circle
    mismatches = np.flatnonzero(joints_ok & ((codes == firmware.Reach.MIN_RADIUS) != expected))
    assert mismatches.size == 0, \
        f"{mismatches.size} mismatches, e.g. {xs[mismatches[0]], ys[mismatches[0]], zs[mismatches[0]]}"
