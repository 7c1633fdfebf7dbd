"""The pure core (kinematics, protocol, simulator physics, calibration) imports no ROS module."""
import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CORE = [REPO / "swiftpro_ros" / "swiftpro_ros" / name for name in ("kinematics", "protocol", "sim", "driver")]
CORE.append(REPO / "calibration" / "swiftpro_calibration")
ROS_MODULES = {"rclpy", "rosidl_runtime_py", "swiftpro_msgs", "std_msgs", "sensor_msgs",
               "geometry_msgs", "std_srvs", "diagnostic_msgs", "builtin_interfaces"}


def imported_top_level_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_core_packages_exist_and_import_no_ros_module():
    files = [f for folder in CORE if folder.is_dir() for f in folder.rglob("*.py")]
    assert files, "no core modules found"
    offenders = {str(f.relative_to(REPO)): sorted(imported_top_level_modules(f) & ROS_MODULES)
                 for f in files if imported_top_level_modules(f) & ROS_MODULES}
    assert offenders == {}
