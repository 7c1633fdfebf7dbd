"""The nodes' edge: a callback that raises is logged and the node goes on; a service always answers."""
import threading
import time

from std_srvs.srv import Trigger

from helpers.ros import ros_node
from swiftpro_ros.nodes import edge


class _Log:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text: str) -> None:
        self.errors.append(text)


def test_a_timer_callback_that_raises_does_not_stop_the_spinning():
    log = _Log()
    ticks = []
    with ros_node("edge_spin") as (node, executor):
        def tick() -> None:
            ticks.append(time.monotonic())
            if len(ticks) == 1:
                raise RuntimeError("first tick fails")

        node.create_timer(0.02, tick)
        spinner = threading.Thread(target=edge.spin, args=(executor, log), daemon=True)
        spinner.start()
        deadline = time.monotonic() + 10
        while len(ticks) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        executor.shutdown()
        spinner.join(timeout=5)
    assert len(ticks) >= 5  # the node went on after the failure
    assert any("first tick fails" in e for e in log.errors)
    assert not spinner.is_alive()  # and stops when the executor does


def test_a_service_whose_handler_raises_answers_failure_with_the_reason():
    log = _Log()

    def handler(request, response):
        raise KeyError("L")

    response = edge.answered(log, "move_to", handler)(Trigger.Request(), Trigger.Response())
    assert not response.success and response.message == "move_to failed: KeyError: 'L'"
    assert log.errors == [response.message]


def test_a_failure_after_shutdown_is_dropped_quietly():
    log = _Log()

    def fail() -> None:
        raise RuntimeError("context gone")

    edge.quietly(log, "diagnostics", fail, alive=lambda: False)
    assert log.errors == []
    edge.quietly(log, "diagnostics", fail, alive=lambda: True)
    assert log.errors == ["diagnostics failed: RuntimeError: context gone"]


def test_a_callback_failing_as_a_signal_shuts_the_context_down_ends_the_spinning_without_a_word():
    """rclpy's signal thread wakes the executor first and shuts the context down after: a callback
    failing in between is the shutdown's, and logging it then fails to reach /rosout."""
    log = _Log()
    with ros_node("edge_shutdown_race") as (node, executor):
        def tick() -> None:
            threading.Timer(0.05, executor.context.try_shutdown).start()  # the context ends a moment later
            raise RuntimeError("caught by the shutdown")

        node.create_timer(0.02, tick)
        spinner = threading.Thread(target=edge.spin, args=(executor, log), daemon=True)
        spinner.start()
        spinner.join(timeout=10)
        assert not spinner.is_alive()
    assert log.errors == []
