import io

import numpy as np
import pytest
import yourdfpy

from swiftpro_ros.kinematics import vector_loop
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.kinematics.joints import JOINT_NAMES, joint_positions
from swiftpro_ros.kinematics.urdf import expand_urdf


def load(geometry: Geometry, prefix: str = "") -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(expand_urdf(geometry, prefix=prefix)), build_scene_graph=True,
                              load_meshes=False, build_collision_scene_graph=False)


def point(robot: yourdfpy.URDF, link: str, local_mm=(0.0, 0.0, 0.0)) -> np.ndarray:
    transform = robot.get_transform(link, "Base")
    return (transform[:3, :3] @ (np.asarray(local_mm) / 1000.0) + transform[:3, 3]) * 1000.0


def test_urdf_has_the_makers_joint_names_and_a_tool_link_per_mode():
    robot = load(Geometry.nominal())
    assert robot.actuated_joint_names == list(JOINT_NAMES)
    for link in ("tool_point", "tool_normal", "tool_laser", "tool_print_3d", "tool_pen"):
        assert link in robot.link_map


def test_a_prefix_goes_before_every_link_and_joint_name_and_changes_nothing_else(perturbed_geometry):
    plain, prefixed = load(perturbed_geometry), load(perturbed_geometry, prefix="arm2_")
    assert set(prefixed.link_map) == {f"arm2_{link}" for link in plain.link_map}
    assert prefixed.actuated_joint_names == [f"arm2_{joint}" for joint in JOINT_NAMES]
    joints = np.radians([10.0, 40.0, -30.0, -10.0, 20.0, 15.0, -5.0, 30.0, -20.0])
    plain.update_cfg(dict(zip(JOINT_NAMES, joints)))
    prefixed.update_cfg(dict(zip(prefixed.actuated_joint_names, joints)))
    assert np.allclose(plain.get_transform("tool_point", "Base"),
                       prefixed.get_transform("arm2_tool_point", "arm2_Base"))


@pytest.mark.parametrize("geometry_kind", ["nominal", "perturbed"])
def test_tool_link_lands_where_the_kinematics_says_for_1000_poses(reachable_angles, perturbed_geometry,
                                                                 geometry_kind):
    geometry = Geometry.nominal() if geometry_kind == "nominal" else perturbed_geometry
    robot = load(geometry)
    base, left, right = (a[:1000] for a in reachable_angles)
    solution = vector_loop.solve(geometry, base, left, right)
    joints = joint_positions(geometry, solution, base, left, right)
    worst_mm, worst_tilt = 0.0, 0.0
    for i in range(len(base)):
        robot.update_cfg(dict(zip(JOINT_NAMES, joints[i])))
        worst_mm = max(worst_mm, np.abs(point(robot, "tool_point") - solution.tool[i]).max())
        effector_x = robot.get_transform("Link4", "Base")[:3, 0]
        tilt = np.degrees(np.arcsin(effector_x[2]))
        worst_tilt = max(worst_tilt, abs(tilt - solution.effector_tilt_deg[i]))
        if geometry_kind == "nominal":
            assert abs(tilt) < 1e-6  # the effector stays level
    assert worst_mm < 1e-3  # 1e-6 m
    assert worst_tilt < 1e-6


def test_urdf_passive_links_close_every_loop(perturbed_geometry):
    g = perturbed_geometry
    robot = load(g)
    base, left, right = np.array([60.0, 120.0]), np.array([40.0, 90.0]), np.array([25.0, 50.0])
    sol = vector_loop.solve(g, base, left, right)
    joints = joint_positions(g, sol, base, left, right)
    bend = np.radians(g["lever_bend_deg"])
    for i in range(2):
        robot.update_cfg(dict(zip(JOINT_NAMES, joints[i])))
        rod_end = point(robot, "Link6", (g["connecting_rod_mm"], 0, 0))
        lever_end = point(robot, "Link3",
                          (g["lever_mm"] * np.cos(np.pi + bend), 0, g["lever_mm"] * np.sin(np.pi + bend)))
        assert np.abs(rod_end - lever_end).max() < 1e-6
        rear_end = point(robot, "Link7", (g["rear_rod_mm"], 0, 0))
        assert np.abs(rear_end - point(robot, "Link8", (g["plate_rear_mm"], 0, 0))).max() < 1e-6
        front_end = point(robot, "Link9", (g["front_rod_mm"], 0, 0))
        effector_pivot = point(robot, "Link4", (g["effector_forward_mm"], 0, g["effector_up_mm"]))
        assert np.abs(front_end - effector_pivot).max() < 1e-6
