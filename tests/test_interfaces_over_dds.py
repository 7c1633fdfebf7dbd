"""swiftpro_msgs is a real rosidl build: its messages and services cross process boundaries over DDS."""
import os
import subprocess
import sys
from pathlib import Path

from helpers.ros import call_idempotent, ros_node, spin_until
from swiftpro_ros.processes import ChildProcesses, python_module

HELPERS = Path(__file__).resolve().parent / "helpers"


def test_swiftpro_state_published_here_is_printed_by_echo_process():
    from swiftpro_msgs.msg import SwiftproState

    with ChildProcesses() as children, ros_node("state_publisher") as (node, executor):
        echo = children.start(
            python_module("swiftpro_ros.nodes.echo_node", "--count", "3", "--timeout", "30"),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        publisher = node.create_publisher(SwiftproState, "SwiftproState_topic", 10)
        msg = SwiftproState(motor_angle1=91.5, motor_angle2=45.25, motor_angle3=12.75, x=210.5,
                            y=-3.25, z=88.0, pump=1, swiftpro_status=1, gripper=0)

        def published_and_echo_done() -> bool:
            publisher.publish(msg)
            return echo.poll() is not None

        spin_until(executor, published_and_echo_done, 40.0, "the echo process to print 3 states")
        out, err = echo.communicate(timeout=5)
    assert echo.returncode == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 3
    assert "B=91.50 L=45.25 R=12.75" in lines[0]
    assert "x=210.50 y=-3.25 z=88.00" in lines[0]
    assert "pump=1 attached=1 gripper=0" in lines[0]


def test_moveto_service_round_trip_to_another_process():
    from swiftpro_msgs.srv import MoveTo

    with ChildProcesses() as children, ros_node("moveto_client") as (node, executor):
        server = children.start([sys.executable, str(HELPERS / "moveto_echo_server.py")],
                                stdout=subprocess.PIPE)
        client = node.create_client(MoveTo, "moveto_echo")
        spin_until(executor, client.service_is_ready, 30.0, "the MoveTo server in another process")
        response = call_idempotent(executor, client, MoveTo.Request(x=200.0, y=-10.5, z=120.25), 30.0,
                                   "the MoveTo response")
        server_pid = server.pid
    assert response.success
    assert (response.x, response.y, response.z) == (200.0, -10.5, 120.25)
    assert response.message == f"echo from pid {server_pid}"
    assert server_pid != os.getpid()


def test_echo_reports_failure_when_nothing_is_published():
    result = subprocess.run(
        python_module("swiftpro_ros.nodes.echo_node", "--topic", "nobody_publishes_here",
                      "--count", "1", "--timeout", "1"),
        capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert "got 0 of 1 messages on nobody_publishes_here" in result.stderr
