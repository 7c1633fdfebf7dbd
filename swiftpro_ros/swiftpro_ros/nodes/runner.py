"""Running one node as a process: init, spin until Ctrl-C or SIGTERM, always shut down."""
from __future__ import annotations

import signal
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions, install_signal_handlers

from swiftpro_ros.nodes import edge
from swiftpro_ros.processes import ending_within, signals_held, stop_like_ctrl_c


def init_holding_signals(args: list[str]) -> None:
    """``rclpy.init`` with Ctrl-C and SIGTERM ours while the nodes are made (``hand_signals_to_rclpy``
    after): a node shows in the graph before it is whole, and a signal then shut the context down
    under its constructor (its executor half made, its log lines failing to reach /rosout)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, stop_like_ctrl_c)
    signal.signal(signal.SIGTERM, stop_like_ctrl_c)


def hand_signals_to_rclpy() -> None:
    """From here rclpy's handlers take Ctrl-C and SIGTERM: they shut the context down and wake the
    executor (ExternalShutdownException). Neither is passed on: a KeyboardInterrupt as well would
    be raised wherever the main thread stands, a finalizer among them, where Python can only print
    it as "Exception ignored" (CI saw one in ``rclpy.task.Future.__del__`` at Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # what rclpy's handler passes a signal on to: nothing
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    install_signal_handlers(SignalHandlerOptions.ALL)


def run_node(make_node: Callable[[], Node], make_executor: Callable[[], Executor] = SingleThreadedExecutor,
             on_exit: Callable[[Node], None] | None = None) -> int:
    """``make_node`` may raise ``SystemExit`` with a message: printed, exit code 2. The executor is
    made after ``rclpy.init()``, which it needs."""
    init_holding_signals(sys.argv)
    node: Node | None = None
    executor: Executor | None = None
    try:
        with signals_held(raise_at_end=True):  # a signal while the node is made: its end once made
            executor = make_executor()
            node = make_node()
            executor.add_node(node)
        hand_signals_to_rclpy()
        edge.spin(executor, node.get_logger())
    except SystemExit as error:  # make_node's refusal
        print(error, file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # a signal shut the context down while the node or its executor was being made (rcl then
        # refuses them): the end all the same
    finally:
        if node is not None and on_exit is not None:
            on_exit(node)
        with ending_within(sys.argv[0].rsplit("/", 1)[-1]):
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0
