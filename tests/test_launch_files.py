"""The launch files (ROS 2 launch is not on PyPI: read as Python source): each declares what a user
passes, and hands the namespace and the frame prefix to the nodes."""
import ast
from pathlib import Path

import pytest

LAUNCH = Path(__file__).resolve().parents[1] / "launch"


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) == name]


@pytest.mark.parametrize("file", ["swift_control.launch.py", "pro_display.launch.py"])
def test_launch_file_takes_a_namespace_and_a_frame_prefix_for_several_arms(file):
    tree = ast.parse((LAUNCH / file).read_text())
    declared = {c.args[0].value for c in calls(tree, "DeclareLaunchArgument")}
    assert {"port", "namespace", "frame_prefix"} <= declared
    used = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    assert "namespace" in used and "frame_prefix" in used
    nodes = calls(tree, "Node")
    assert any(k.arg == "namespace" for node in nodes for k in node.keywords)
