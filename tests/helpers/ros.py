"""rclpy helpers for tests: an initialised context and waits that always end."""
from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


@contextmanager
def ros_node(name: str) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)  # a test may have shut it down, as a signal does


@contextmanager
def hosted(executor, node: Node) -> Iterator[Node]:
    """Spin a node under test on the test's executor; remove and destroy it afterwards, also when
    the test fails."""
    executor.add_node(node)
    try:
        yield node
    finally:
        executor.remove_node(node)
        node.destroy_node()


def spin_until(executor: SingleThreadedExecutor, condition: Callable[[], bool], timeout_s: float,
               what: str) -> None:
    """Spin until ``condition()`` holds; fail with ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        executor.spin_once(timeout_sec=0.05)


def wait_future(executor: SingleThreadedExecutor, future, timeout_s: float, what: str):
    spin_until(executor, future.done, timeout_s, what)
    return future.result()


def call_idempotent(executor: SingleThreadedExecutor, client, request, timeout_s: float, what: str,
                    attempts: int = 3):
    """Call a service that may safely run twice, asking again if a reply does not come.

    Right after discovery a Fast DDS server can see the request before it has matched the
    client's reply reader; it then drops the reply ("failed to send response (timeout)", seen
    under load), and the client would wait forever.
    """
    for _ in range(attempts):
        future = client.call_async(request)
        deadline = time.monotonic() + timeout_s / attempts
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if future.done():
            return future.result()
        client.remove_pending_request(future)
    raise AssertionError(f"timed out after {timeout_s} s ({attempts} requests) waiting for {what}")


class Inbox:
    """Collects the messages of one subscription."""

    def __init__(self, node: Node, msg_type, topic: str, qos=10) -> None:
        self.messages: list = []
        node.create_subscription(msg_type, topic, self.messages.append, qos)

    @property
    def last(self):
        return self.messages[-1]

    def clear(self) -> None:
        self.messages.clear()
