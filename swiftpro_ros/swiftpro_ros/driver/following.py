"""Following a timed path: its samples streamed as moves ahead of time, with the link's flow
control, so the firmware's planner joins them; progress and tracking error from the arm's reports.

The firmware times the motion (each move's F makes it last its sample period); the follower keeps
what is queued short (``AHEAD_S``: also within 4.x's 17 planner blocks, so it never stops reading)
so a stop or a new path acts soon, and never lets the queue run dry early: a move that would
start before its time is held until then. A new path replaces the
running one where the moves already sent end; ``stop`` ends it.
"""
from __future__ import annotations

import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swiftpro_ros.driver.core import REPLY_GRACE_S, ArmState, SwiftproDriver, crosses_min_radius
from swiftpro_ros.driver.trajectory import TimedPath
from swiftpro_ros.errors import TrajectoryError
from swiftpro_ros.protocol.pending import CommandError, PendingCommand
from swiftpro_ros.protocol.pending import Outcome as CommandOutcome

log = logging.getLogger("swiftpro_ros.driver")
AHEAD_S = 0.4  # how much motion is queued ahead of the arm at most
START_DELAY_S = 0.005  # a move's time to reach the board and start (40 bytes at 115200 baud: 3.5 ms)
END_TIMEOUT_S = 10.0  # after the last sample's time, how long the motion may take to end
CATCH_UP_S = 1.0  # a lateness the reports show is made up over this long
MAX_SHRINK = 0.4  # a move asked to make up time is at most this much of its own time shorter
FRESH_REPORT_S = 0.5  # a report older than this says nothing about the lateness now


class Outcome(enum.Enum):
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    REPLACED = "replaced"
    STOPPED = "stopped"
    ABORTED = "aborted"


@dataclass(frozen=True)
class Progress:
    """Where a followed path stands, from one report of the arm."""

    elapsed_s: float  # since the path's time 0
    duration_s: float
    desired_mm: tuple[float, float, float]  # where the tool should be now, by the model
    actual_mm: tuple[float, float, float]  # where it is, by the model of the reported angles
    tracking_error_mm: float  # distance between the two
    path_deviation_mm: float  # distance from the tool to the path, whenever
    lateness_s: float  # how late the tool is along the path (negative: early)
    outcome: Outcome = Outcome.RUNNING
    message: str = ""
    # Streamed moves whose acknowledgement never came (lost on the line, or their reply was): each
    # ran, or the arm went straight from the move before it to the one after. 3.x: known as the
    # next reply comes; 4.x (replies at idle, without ids): counted at the path's end.
    unconfirmed_moves: int = 0


@dataclass
class Job:
    """One path being followed."""

    path: TimedPath
    start: float = 0.0  # time.monotonic() of the path's time 0
    outcome: Outcome = Outcome.RUNNING
    message: str = ""
    done: threading.Event = field(default_factory=threading.Event)
    samples: list[Progress] = field(default_factory=list)
    cancelled: bool = False
    unconfirmed_moves: int = 0  # Progress.unconfirmed_moves

    def wait(self, timeout: float | None = None) -> Outcome:
        if not self.done.wait(timeout):
            raise TimeoutError("the trajectory has not ended")
        return self.outcome


class Follower:
    """Streams paths to one driver, one at a time; ``on_progress`` hears every report while one runs."""

    def __init__(self, driver: SwiftproDriver) -> None:
        self.driver = driver
        self._lock = threading.Lock()
        self._job: Job | None = None
        self._thread: threading.Thread | None = None
        self._progress_callbacks: list[Callable[[Progress], None]] = []
        self._queued_until = 0.0  # when the moves sent so far end, by their times
        self._last_sent: np.ndarray | None = None
        driver.on_state(self._on_state)

    def on_progress(self, callback: Callable[[Progress], None]) -> None:
        self._progress_callbacks.append(callback)

    @property
    def running(self) -> bool:
        job = self._job
        return job is not None and not job.done.is_set()

    def follow(self, path: TimedPath) -> Job:
        """Start following ``path`` (replacing a running one); returns at once."""
        if len(path.times) < 2:
            raise TrajectoryError("the trajectory needs two points at least")
        self._check_min_radius(path)
        job = Job(path)
        with self._lock:
            previous, self._job = self._job, job
            if previous is not None and not previous.done.is_set():
                previous.cancelled = True
            self._thread = threading.Thread(target=self._run, args=(job, previous), daemon=True, name="trajectory")
        self._thread.start()
        return job

    def stop(self) -> None:
        """End the running path (the caller stops the arm)."""
        with self._lock:
            job = self._job
        if job is not None and not job.done.is_set():
            job.cancelled = True
            self._end(job, Outcome.STOPPED, "stopped")

    def _check_min_radius(self, path: TimedPath) -> None:
        """3.x refuses a straight move through its minimum radius (E26): no sample pair may."""
        if not self.driver.link.dialect.straight_moves:
            return
        mode = self.driver.model.mode
        crosses = [crosses_min_radius(a, b, mode) for a, b in zip(path.sent, path.sent[1:])]
        if any(crosses):
            k = crosses.index(True)
            raise TrajectoryError(f"between {path.times[k]:.2f} and {path.times[k + 1]:.2f} s the tool would pass "
                                  "through the firmware's minimum radius (3.x refuses such a move, E26)")

    # ---- the stream ----
    def _run(self, job: Job, previous: Job | None) -> None:
        driver, link = self.driver, self.driver.link
        stops = driver._stops
        try:
            driver.wait_ready()
            if previous is not None:
                previous.done.wait(5.0)  # its thread sends nothing more once cancelled
            now = time.monotonic()
            # After a replaced path the new one starts where the moves already sent end.
            job.start = max(now + START_DELAY_S, self._queued_until)
            if self._queued_until <= now:
                driver._resync()
            self._last_sent = None
            path = job.path
            # 4.x holds every move's reply until the arm is idle (and keeps 20): waiting for them
            # would halt the arm every few moves, so its moves go without ids (their bare oks are
            # ignored), and one more, to where they end, whose reply comes when the path has
            # ended. The whole path was checked against the firmware's rules before; 3.x answers
            # each move once planned, so its moves are tracked one by one.
            untracked = link.dialect.move_replies_at_idle
            remaining = lambda: max(job.start + path.duration - time.monotonic(), 0.0) + END_TIMEOUT_S  # noqa: E731
            sent: list[PendingCommand] = []
            tracked: list[PendingCommand] = []  # every move sent with an id
            arm_done_at = job.start  # when the arm will have run what was sent, as the moves' speeds say
            for k in range(1, len(path.times)):
                begins = job.start + path.times[k - 1]
                # Hold the move until it is due: no earlier than AHEAD_S before its time, and only at
                # its time if the arm would otherwise run dry and start it early.
                due = begins - AHEAD_S if self._queued_until >= begins - 1e-3 else begins - START_DELAY_S
                while not job.cancelled and time.monotonic() < due:
                    time.sleep(min(0.01, max(due - time.monotonic(), 0.0)))
                if job.cancelled or driver._stops != stops:
                    break
                a, b = path.sent[k - 1], path.sent[k]
                dt = path.times[k] - path.times[k - 1]
                if self._last_sent is not None:
                    a = self._last_sent
                distance = float(np.linalg.norm(b - a))
                if distance < 1e-3:  # standing still: nothing to send; the arm stands idle, queued nothing
                    continue
                # The firmware may run moves slower than their F says (4.x's sensor reads in its main
                # loop starve its steppers; 3.2.0's reports hold its loop): when the reports show the
                # arm late, the next moves are asked to make it up over CATCH_UP_S.
                shrink = min(self._lateness(job) * dt / CATCH_UP_S, MAX_SHRINK * dt)
                # Of the Fs at hand (3.2.0's reached speeds come in steps), the one that ends this
                # move nearest its time, given where the moves before leave the arm.
                starts = max(arm_done_at, begins)
                goal = job.start + path.times[k] - shrink
                choice = min(driver._feed_choices(a, b, distance / (dt - shrink) * 60.0),
                             key=lambda c: abs(starts + c.duration_s - goal))
                arm_done_at, feed = starts + choice.duration_s, choice.feed
                if untracked:
                    link.send_untracked("G0", X=b[0], Y=b[1], Z=b[2], F=feed)
                else:
                    sent.append(link.send("G0", remaining() + REPLY_GRACE_S, X=b[0], Y=b[1], Z=b[2], F=feed))
                    tracked.append(sent[-1])
                self._last_sent = b
                self._queued_until = max(self._queued_until, begins, time.monotonic()) + dt
                for command in [c for c in sent if c.done()]:  # each seen here once: sent keeps the rest
                    if _unconfirmed(command):
                        job.unconfirmed_moves += 1
                    else:
                        command.wait(0)  # a refused or failed move ends the path (CommandError)
                sent = [c for c in sent if not c.done()]
            if untracked and self._last_sent is not None and not (job.cancelled or driver._stops != stops):
                # A move to where the stream ends: its reply comes once the arm is idle (at the end, or
                # for a moment mid-path: wait_motion then waits for the arm at rest).
                x, y, z = self._last_sent
                # The lines run before the arm is next idle come to whole laps of the firmware's 20
                # reply slots, or every later reply would wait (reply_slots.py).
                link.close_reply_lap(lines_after=1)
                sent.append(link.send("G0", remaining() + REPLY_GRACE_S, X=x, Y=y, Z=z, F=feed))
            if self._last_sent is not None:  # where the firmware's planner stands once what was sent has run
                driver.sent_path(sent, self._last_sent)
            if job.cancelled or driver._stops != stops:
                self._end(job, Outcome.STOPPED if driver._stops != stops else Outcome.REPLACED,
                          "stopped" if driver._stops != stops else "replaced by a new trajectory")
                return
            # The last move's reply is enough: the replies come in order (moves' ones, on 4.x, at idle).
            driver.wait_motion(sent[-1:], time.monotonic() + remaining(), stops, remaining())
            if driver._stops != stops:
                self._end(job, Outcome.STOPPED, "stopped")
            else:
                if untracked:
                    # After a moment of starved motion mid-path the slots may have lapped: brought back
                    # in step, every reply the firmware still held has come, and those that did not
                    # were lost on the line (either way).
                    job.unconfirmed_moves = link.bring_reply_slots_in_step().unanswered
                else:
                    job.unconfirmed_moves = sum(_unconfirmed(c) for c in tracked)
                message = "trajectory followed"
                if job.unconfirmed_moves:
                    message += (f"; {job.unconfirmed_moves} streamed line(s) went unacknowledged (lost on the line, "
                                "or their replies were): each ran, or the arm went straight past it")
                    log.warning(message)
                self._end(job, Outcome.SUCCEEDED, message)
        except CommandError as error:
            self._end(job, Outcome.STOPPED if driver._stops != stops else Outcome.ABORTED, error.reason)
        except Exception as error:  # a bug must still end the job, said
            log.exception("trajectory")
            self._end(job, Outcome.ABORTED, f"{type(error).__name__}: {error}")

    def _end(self, job: Job, outcome: Outcome, message: str) -> None:
        with self._lock:
            if job.done.is_set():
                return
            job.outcome, job.message = outcome, message
            job.done.set()
        last = job.samples[-1] if job.samples else None
        if last is not None:
            final = Progress(last.elapsed_s, last.duration_s, last.desired_mm, last.actual_mm,
                             last.tracking_error_mm, last.path_deviation_mm, last.lateness_s, outcome, message,
                             job.unconfirmed_moves)
            self._tell(final)
        if outcome is Outcome.STOPPED or outcome is Outcome.ABORTED:
            self._queued_until = 0.0

    @staticmethod
    def _lateness(job: Job) -> float:
        """How late the arm is along the path by its latest report (0 if early, or none lately)."""
        last = job.samples[-1] if job.samples else None
        if last is None or time.monotonic() - job.start - last.elapsed_s > FRESH_REPORT_S:
            return 0.0
        return max(last.lateness_s, 0.0)

    # ---- progress ----
    def _on_state(self, state: ArmState) -> None:
        job = self._job
        if job is None or job.done.is_set() or job.start == 0.0 or not state.valid:
            return
        elapsed = state.stamp - (time.time() - time.monotonic()) - job.start
        if elapsed < 0:
            return
        path = job.path
        actual = np.array([state.x_mm, state.y_mm, state.z_mm])
        if not np.all(np.isfinite(actual)):
            return
        desired = path.point_at(elapsed)
        progress = Progress(elapsed, path.duration, tuple(desired), tuple(actual),
                            float(np.linalg.norm(actual - desired)), path.deviation(actual),
                            path.lateness(elapsed, actual), unconfirmed_moves=job.unconfirmed_moves)
        job.samples.append(progress)
        self._tell(progress)

    def _tell(self, progress: Progress) -> None:
        for callback in self._progress_callbacks:
            try:
                callback(progress)
            except Exception:  # a listener's bug must not end the stream
                log.exception("trajectory progress listener")


def _unconfirmed(command: PendingCommand) -> bool:
    """A move whose reply was lost where it could not be sent again (a later move had gone)."""
    return command.outcome is CommandOutcome.FAILED and command.maybe_ran
