"""The pure core (kinematics, protocol, simulator physics, driver, calibration) imports no ROS module.

Checked at run time: a fresh interpreter imports every core module, then reports what is in its
``sys.modules``. A ROS module is any package of the ROS installation's ament index (rclpy, every
message package, swiftpro_msgs, ...), however it got imported: directly, relatively, through
another module (``from swiftpro_ros.nodes import params``) or by ``importlib``.
"""
import json
import subprocess
import sys
from pathlib import Path

from ament_index_python import get_packages_with_prefixes

REPO = Path(__file__).resolve().parents[1]
CORE = [REPO / "swiftpro_ros" / "swiftpro_ros" / name
        for name in ("kinematics", "protocol", "sim", "driver", "view", "camera")]
CORE.append(REPO / "calibration" / "swiftpro_calibration")

# Imports each module given on the command line; prints, per module, the top-level names it added
# to sys.modules (a module imported by an earlier one is not imported again).
IMPORTER = """
import importlib, json, sys
added = {}
for name in sys.argv[1:]:
    before = set(sys.modules)
    importlib.import_module(name)
    added[name] = sorted({m.split(".")[0] for m in set(sys.modules) - before})
print(json.dumps(added))
"""


def core_modules() -> list[str]:
    modules = []
    for folder in CORE:
        root = folder
        while (root / "__init__.py").is_file():  # up to the source root that holds the top package
            root = root.parent
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            modules.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return modules


def test_core_packages_exist_and_import_no_ros_module(tmp_path):
    modules = core_modules()
    assert len(modules) > 20, modules
    ros = set(get_packages_with_prefixes())
    assert {"rclpy", "rcl_interfaces", "std_msgs", "swiftpro_msgs"} <= ros  # the index is the one in use
    result = subprocess.run([sys.executable, "-c", IMPORTER, *modules], capture_output=True, text=True,
                            timeout=120, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    added = json.loads(result.stdout)
    assert list(added) == modules
    offenders = {module: sorted(set(names) & ros) for module, names in added.items() if set(names) & ros}
    assert offenders == {}
