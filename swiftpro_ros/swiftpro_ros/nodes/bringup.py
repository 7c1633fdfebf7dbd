"""`swiftpro_bringup` and the standalone driver executables.

``swiftpro_bringup``: the whole driver in one process (the roles of the maker's
``swift_control.launch`` and ``pro_display.launch``): the port owner ``swiftpro_driver``, the
write and state nodes sharing it, and optionally the rviz node. ``swiftpro_write_node`` and
``swiftpro_state_node`` alone each own the port too (the port is opened exclusively, so two
processes never share it silently).
"""
from __future__ import annotations

import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor

from swiftpro_ros.nodes.runner import hand_signals_to_rclpy, init_holding_signals
from swiftpro_ros.processes import ending_within, signals_held


def run(with_write: bool, with_state: bool) -> int:
    from swiftpro_ros.nodes import edge
    from swiftpro_ros.nodes.driver_node import DriverNode
    from swiftpro_ros.nodes.state_node import StateNode
    from swiftpro_ros.nodes.write_node import WriteNode

    init_holding_signals(sys.argv)
    nodes = []
    threads: list[threading.Thread] = []
    try:
        with signals_held(raise_at_end=True):  # a signal while the nodes are made: their end once made
            # One executor per node: a command topic wakes only the write node's executor (low
            # latency), while the driver's blocking services (move_to waits for the motion) get
            # their own threads.
            executors = [MultiThreadedExecutor(num_threads=3)] + [SingleThreadedExecutor()
                                                                    for _ in range(int(with_write) + int(with_state))]
            driver_node = DriverNode()
            nodes.append(driver_node)
            if with_write:
                nodes.append(WriteNode(driver_node.driver))
            if with_state:
                state_node = StateNode(driver_node.driver)
                driver_node.on_model_change(state_node.publish_description)
                nodes.append(state_node)
            for executor, node in zip(executors, nodes):
                executor.add_node(node)
        hand_signals_to_rclpy()
        stop = threading.Event()
        threads = [threading.Thread(target=edge.spin, args=(e, n.get_logger(), stop), daemon=True)
                   for e, n in zip(executors[1:], nodes[1:])]
        for thread in threads:
            thread.start()
        try:
            edge.spin(executors[0], driver_node.get_logger())
        finally:
            # Nothing may be shut down or destroyed while another thread is still inside one of
            # the executors (waiting on a wait set that holds its guard condition, or in a timer
            # callback): that crashed the process now and then (SIGSEGV at Ctrl-C). So: the spin
            # threads end first, then the port's own threads, then the executors, then the nodes.
            stop.set()
            for thread in threads:
                thread.join(timeout=5.0)
            driver_node.link.close()
            for executor in executors:
                executor.shutdown(timeout_sec=1.0)
    except SystemExit as error:
        print(error, file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down while the nodes were being made (rcl then refuses them)
        if nodes:
            nodes[0].link.close()
    finally:
        with ending_within(sys.argv[0].rsplit("/", 1)[-1]):
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown()
    return 0


def bringup_main() -> int:
    return run(with_write=True, with_state=True)


def write_main() -> int:
    return run(with_write=True, with_state=False)


def state_main() -> int:
    return run(with_write=False, with_state=True)


if __name__ == "__main__":
    sys.exit(bringup_main())
