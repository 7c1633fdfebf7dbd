"""The FollowJointTrajectory this project builds where ROS brings no control_msgs (the PyPI venv)
is, to a client, the real one: its type hashes are control_msgs 5.8.0's, so MoveIt's action client
and the driver's server match."""
import json
from pathlib import Path

import pytest
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

# RIHS01 hashes of control_msgs 5.8.0 (jazzy), computed by rosidl_generator_type_description
# (Jazzy) from that package's own interface files, as this repository held them unchanged until
# 2026-12-24 (`git show 4f4dfb1:tools/control_msgs_subset/action/FollowJointTrajectory.action`).
REAL = {
    "action/FollowJointTrajectory": "RIHS01_738ebcb7a2d7cfa42f9f1001cc99ce3a4383d1cfe508015d9be8485e4b1c66f6",
    "msg/JointTolerance": "RIHS01_c254f9cece0f3b733017b6990fd46d1326e25242d6b8844398c97d9a88e7d648",
    "msg/JointComponentTolerance": "RIHS01_739ea7566931944d33830fa10f1bf5e7a7fbdc3172bce7a7eaac642bd6e3ffa4",
}


def share() -> Path:
    try:
        return Path(get_package_share_directory("control_msgs"))
    except PackageNotFoundError:
        pytest.fail("no control_msgs installed: `make setup` builds tools/control_msgs_subset")


@pytest.mark.parametrize("interface", sorted(REAL))
def test_each_interface_has_the_real_package_s_type_hash(interface):
    description = json.loads((share() / f"{interface}.json").read_text())
    own = next(h["hash_string"] for h in description["type_hashes"]
               if h["type_name"] == f"control_msgs/{interface}")
    assert own == REAL[interface]


def test_the_action_s_goal_result_and_feedback_carry_the_fields_a_client_sends():
    from control_msgs.action import FollowJointTrajectory

    goal = FollowJointTrajectory.Goal()
    fields = set(goal.get_fields_and_field_types())
    assert {"trajectory", "path_tolerance", "goal_tolerance", "goal_time_tolerance"} <= fields
    assert FollowJointTrajectory.Result.GOAL_TOLERANCE_VIOLATED == -5
