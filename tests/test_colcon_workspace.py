"""The repo is also a real ROS 2 workspace source: colcon builds both packages and installs the
executables where `ros2 run swiftpro_ros <exe>` looks (lib/swiftpro_ros)."""
import os
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


def test_colcon_build_installs_both_packages_and_node_executables(tmp_path):
    workspace = tmp_path / "ws"
    (workspace / "src").mkdir(parents=True)
    (workspace / "src" / "swiftpro").symlink_to(REPO)
    venv = VENV_BIN.parent
    env = dict(os.environ, PATH=f"{VENV_BIN}:{os.environ['PATH']}", AMENT_PREFIX_PATH=str(venv),
               CMAKE_PREFIX_PATH=str(venv))
    build = subprocess.run(
        [str(VENV_BIN / "colcon"), "build", "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}",
         "-DBUILD_TESTING=OFF"],
        cwd=workspace, env=env, capture_output=True, text=True, timeout=400)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    assert "Finished <<< swiftpro_msgs" in build.stdout
    assert "Finished <<< swiftpro_ros" in build.stdout

    install = workspace / "install"
    executables = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    for name in executables:
        assert (install / "swiftpro_ros" / "lib" / "swiftpro_ros" / name).is_file(), name
    assert (install / "swiftpro_ros" / "share" / "ament_index" / "resource_index" / "packages"
            / "swiftpro_ros").is_file()
    assert (install / "swiftpro_msgs" / "share" / "swiftpro_msgs" / "msg" / "SwiftproState.msg").is_file()

    # Run an installed executable the way `ros2 run` would, in the installed workspace's environment
    # only: it must import the installed packages, not this checkout.
    probe = subprocess.run(
        ["sh", "-c", ". install/setup.sh && python -c 'import swiftpro_msgs.msg, swiftpro_ros.resources "
         "as r; print(swiftpro_msgs.msg.__file__); print(r.share_dir())' && "
         "install/swiftpro_ros/lib/swiftpro_ros/swiftpro_echo --help"],
        cwd=workspace, env={"PATH": env["PATH"], "HOME": os.environ.get("HOME", "/root")},
        capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    msgs_path, share, *_ = probe.stdout.splitlines()
    assert msgs_path.startswith(str(install / "swiftpro_msgs"))
    assert share == str(install / "swiftpro_ros" / "share" / "swiftpro_ros")
    assert "usage: swiftpro_echo" in probe.stdout
