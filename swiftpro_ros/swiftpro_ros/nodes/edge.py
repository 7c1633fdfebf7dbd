"""The nodes' edge: no exception from a callback, a timer or a thread ever ends a node.

Expected failures (a refused target, a lost link) are answered where they happen; these wrappers
catch what nobody expected, log it once, and answer a service with ``success = False`` and the
reason, so a client is never left waiting and the process lives on.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.executors import Executor, ExternalShutdownException

# rclpy's signal thread wakes the executor before it shuts the context down: a callback caught in
# between fails while the context still says ok, and is the shutdown's, not a fault.
SHUTDOWN_RACE_S = 0.3


def spin(executor: Executor, logger: Any, stop: threading.Event | None = None) -> None:
    """``executor.spin()``, except that a callback that raises is logged and spinning goes on; it
    ends with the context, or when ``stop`` is set (within half a second)."""
    while (executor.context.ok() and not getattr(executor, "_is_shutdown", False)
           and not (stop is not None and stop.is_set())):
        try:
            executor.spin_once(timeout_sec=0.5)
        except ExternalShutdownException:  # Ctrl-C or SIGTERM shut the context down: the end
            return
        except Exception as error:  # the node's edge: anything else has been answered already
            if _ends_within(executor.context.ok, SHUTDOWN_RACE_S):  # caught by the shutdown: nobody to tell
                return
            logger.error(f"a callback failed, the node carries on: {type(error).__name__}: {error}")


def _ends_within(alive: Callable[[], bool], seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while alive():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def answered(logger: Any, what: str, handler: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
    """A service callback that always answers (responses with ``success`` and ``message``)."""
    def callback(request: Any, response: Any) -> Any:
        try:
            return handler(request, response)
        except Exception as error:  # the node's edge
            response.success = False
            response.message = f"{what} failed: {type(error).__name__}: {error}"
            logger.error(response.message)
            return response
    return callback


def quietly(logger: Any, what: str, action: Callable[[], None], alive: Callable[[], bool]) -> None:
    """Run a timer's or thread's work; a failure is logged while the node is ``alive()``, and
    dropped after shutdown (the context is gone, nothing can be published any more)."""
    try:
        action()
    except Exception as error:  # the node's edge
        if not _ends_within(alive, SHUTDOWN_RACE_S):
            logger.error(f"{what} failed: {type(error).__name__}: {error}")
