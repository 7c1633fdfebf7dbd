"""`swiftpro_driver`: the one node that owns the serial port; services and /diagnostics."""
from __future__ import annotations

import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from swiftpro_msgs.msg import ButtonEvent, CartesianPath, TrajectoryProgress
from swiftpro_msgs.srv import MoveTo, Probe
from swiftpro_ros.driver import trajectory
from swiftpro_ros.driver.core import (
    APPROACH_DEG,
    DEFAULT_SPEED_MM_MIN,
    MAX_SPEED_MM_MIN,
    MIN_SPEED_MM_MIN,
    MOVE_TIME_FACTOR,
    MOVE_TIME_MARGIN_S,
    PROBE_DEPTH_MM,
    PROBE_SPEED_MM_MIN,
    STOP_REPLY_TIMEOUT_S,
    SwiftproDriver,
    check_speed,
)
from swiftpro_ros.driver.following import Follower, Outcome, Progress
from swiftpro_ros.driver.model import ArmModel
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.nodes import trajectory_action
from swiftpro_ros.nodes.edge import answered, quietly
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.protocol.pending import CommandError
from swiftpro_ros.protocol.transport import SerialLink


class DriverNode(Node):
    """Owns the port (``port``, ``baud``) through a ``SwiftproDriver``; other nodes share ``.driver``."""

    def __init__(self, name: str = "swiftpro_driver") -> None:
        super().__init__(name)
        port = declare(self, "port", "/dev/ttyACM0", "serial device or pyserial URL of the arm")
        baud = declare(self, "baud", 115200, "serial baud rate, bit/s", 9600, 1000000)
        mode = declare(self, "mode", 0, "end-effector mode: 0 normal, 1 laser, 2 3D print, 3 pen", 0, 3)
        rate = declare(self, "report_rate", 20.0, "position report (@3) rate requested from the arm, Hz "
                       "(4.x gets at most 5: faster reports slow its motion)", 1.0, 100.0)
        calibration = declare(self, "calibration_file", "", "calibrated geometry YAML; empty = firmware model")
        retry = declare(self, "reconnect_period", 1.0, "seconds between attempts to reopen a lost port", 0.05, 60.0)
        in_flight = declare(self, "max_in_flight", 2, "commands sent before their replies arrive", 1, 4)
        self.speed = declare(self, "speed", DEFAULT_SPEED_MM_MIN,
                             "default average speed of the tool along a move, mm/min (sent as the "
                             "firmware's joint-space F)", MIN_SPEED_MM_MIN, MAX_SPEED_MM_MIN)
        move_timeout = declare(self, "move_timeout", 60.0,
                               f"seconds a move may take at most: each is stopped and fails at its own "
                               f"duration x{MOVE_TIME_FACTOR:g} + {MOVE_TIME_MARGIN_S:g} s (or its request's "
                               "timeout), and one that could not end within this is refused", 10.0, 600.0)
        approach = declare(self, "approach_deg", APPROACH_DEG,
                           "with a calibration, every joint ends a move coming up by this much (deg), so the drives' "
                           "backlash is the same each time; 0 = straight in", 0.0, 5.0)
        self.joint_prefix = declare(self, "joint_prefix", "",
                                    "prefix of the URDF joint names in joint trajectories "
                                    "(the state node's frame_prefix)")
        try:
            model = ArmModel.from_file(Mode(mode), calibration or None)
        except SwiftproError as error:
            raise SystemExit(f"{name}: {error}") from None
        self.link = SerialLink(port, baud, max_in_flight=in_flight, retry_period_s=retry)
        self.driver = SwiftproDriver(self.link, model, rate, move_timeout, approach)
        self._model_callbacks: list = []
        self._motion = threading.Lock()  # one waited motion at a time (services run on several threads)
        self._diagnostics_threads: list[threading.Thread] = []
        group = ReentrantCallbackGroup()
        self.diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.buttons = self.create_publisher(ButtonEvent, "~/buttons", 10)
        self.driver.on_button(self._on_button)
        self.targets = self.create_publisher(PointStamped, "~/target", 10)
        self.driver.on_target(self._on_target)
        self.follower = Follower(self.driver)
        self.progress = self.create_publisher(TrajectoryProgress, "~/trajectory_progress", 10)
        self.follower.on_progress(self._on_progress)
        self.create_subscription(JointTrajectory, "~/joint_trajectory", self._on_joint_trajectory, 10,
                                 callback_group=group)
        self.create_subscription(CartesianPath, "~/cartesian_path", self._on_cartesian_path, 10,
                                 callback_group=group)
        # MoveIt's way to run a plan: served where control_msgs is importable (a full ROS install).
        self.trajectory_action = trajectory_action.serve(self, group)
        for kind, name, handler in ((SetBool, "attach", self._attach), (SetBool, "pump", self._pump),
                                    (SetBool, "gripper", self._gripper), (Trigger, "home", self._home),
                                    (Trigger, "stop", self._stop), (Trigger, "reload_calibration", self._reload),
                                    (MoveTo, "move_to", self._move_to), (Probe, "probe", self._probe)):
            self.create_service(kind, f"~/{name}", answered(self.get_logger(), name, handler), callback_group=group)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.link.on_connection_change(self._on_connection_change)
        self.create_timer(1.0, self._diagnostics_tick, callback_group=group)
        if self.link.open(wait_s=2.0):
            self.get_logger().info(f"driving the arm on {port} "
                                   f"({'calibrated' if model.calibrated else 'firmware'} model)")
        else:
            self.get_logger().error(f"cannot open {port} yet ({self.link.stats.last_error}); retrying every {retry} s")

    def on_model_change(self, callback) -> None:
        self._model_callbacks.append(callback)

    def destroy_node(self) -> None:
        # The port's threads and the diagnostics they started end before the publishers go.
        self.link.close()
        for thread in list(self._diagnostics_threads):
            thread.join(timeout=2.0)
        super().destroy_node()

    def _on_target(self, point_mm) -> None:
        """Each target a move is sent to, in metres (for views and logs)."""
        msg = PointStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.point.x, msg.point.y, msg.point.z = (float(v) / 1000.0 for v in point_mm)
        quietly(self.get_logger(), "publishing the target", lambda: self.targets.publish(msg), self.context.ok)

    def _on_button(self, button: int, action: int) -> None:
        """From the link's reader thread: a press of a base button (the firmware no longer acts on it)."""
        msg = ButtonEvent(button=button, action=action)
        msg.stamp = self.get_clock().now().to_msg()
        self.buttons.publish(msg)

    # ---- diagnostics ----
    def _on_connection_change(self, connected: bool, message: str) -> None:
        # rclpy wants one severity per call site, hence two calls.
        if connected:
            self.get_logger().info(message)
        else:
            self.get_logger().error(message)
        thread = threading.Thread(target=self._diagnostics_tick, daemon=True)
        self._diagnostics_threads = [t for t in self._diagnostics_threads if t.is_alive()] + [thread]
        thread.start()

    def _diagnostics_tick(self) -> None:
        quietly(self.get_logger(), "publishing /diagnostics", self.publish_diagnostics, self.context.ok)

    def publish_diagnostics(self) -> None:
        s = self.link.stats
        # The node's full name (arm1/swiftpro_driver) tells several arms apart on the one /diagnostics.
        status = DiagnosticStatus(name=f"{self.get_fully_qualified_name().lstrip('/')}: serial link",
                                  hardware_id=self.link.port)
        if not self.link.connected:
            status.level, status.message = DiagnosticStatus.ERROR, f"disconnected: {s.last_error}"
        elif s.failed or s.rejected or s.bad_lines:
            status.level = DiagnosticStatus.WARN
            status.message = f"connected; {s.rejected} rejected, {s.failed} failed, {s.bad_lines} bad lines"
        else:
            status.level, status.message = DiagnosticStatus.OK, "connected"
        values = {"port": self.link.port, "connected": self.link.connected, "sent": s.sent,
                  "acknowledged": s.acknowledged, "rejected": s.rejected, "failed": s.failed,
                  "timeouts": s.timeouts, "bad_lines": s.bad_lines, "reports": s.reports,
                  "resent": s.resent, "malformed_replies": s.malformed, "late_replies": s.late_replies,
                  "spliced_reports": s.spliced, "probes": s.probes,
                  "disconnects": s.disconnects, "reconnects": s.reconnects, "last_error": s.last_error,
                  "model": "calibrated" if self.driver.model.calibrated else "firmware",
                  "firmware": self.driver.firmware_version or "unknown", "ready": self.driver.ready,
                  "power": self.driver.state.power, "board_resets": s.board_resets}
        values.update({f"E{code}": count for code, count in sorted(s.errors_by_code.items())})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics.publish(msg)

    # ---- calibration in the loop ----
    def load_calibration(self, path: str) -> str:
        model = ArmModel.from_file(self.driver.model.mode, path or None)
        self.driver.model = model
        for callback in self._model_callbacks:
            callback(model)
        return f"using the {'calibrated model from ' + path if path else 'firmware model'}"

    def _on_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name in ("speed", "move_timeout"):  # used from the next move on
                value = parameter.value
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                    return SetParametersResult(successful=False, reason=f"{parameter.name} must be a positive number")
                if parameter.name == "speed":
                    try:
                        check_speed(value)
                    except SwiftproError as error:
                        return SetParametersResult(successful=False, reason=str(error))
                if parameter.name == "speed":
                    self.speed = float(value)
                else:  # the driver's own, the one its moves read
                    self.driver.move_timeout_s = float(value)
            if parameter.name == "calibration_file":
                try:
                    message = self.load_calibration(parameter.value)
                except SwiftproError as error:
                    return SetParametersResult(successful=False, reason=str(error))
                self.get_logger().info(message)
        return SetParametersResult(successful=True)

    def _reload(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            response.message = self.load_calibration(self.get_parameter("calibration_file").value)
            response.success = True
        except SwiftproError as error:
            response.success, response.message = False, str(error)
        return response

    # ---- services ----
    def _call(self, response, action) -> object:
        try:
            action()
            response.success, response.message = True, "done"
        except (CommandError, SwiftproError, ValueError) as error:
            response.success, response.message = False, str(error)
            self.get_logger().error(response.message)
        return response

    def _attach(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        return self._call(response, lambda: self.driver.set_attached(request.data).wait())

    def _pump(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        return self._call(response, lambda: self.driver.set_pump(request.data).wait())

    def _gripper(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        return self._call(response, lambda: self.driver.set_gripper(request.data).wait())

    def _alone(self, response, what: str, run):
        """Run a waited motion (move_to, probe, home) unless another one is running: two clients'
        motions would interleave their moves (a probe's staircase with another's target). A stop
        never waits for this."""
        if self.follower.running:
            response.success = False
            response.message = f"{what}: a trajectory is running (wait for it, or stop it)"
            return response
        if not self._motion.acquire(blocking=False):
            response.success = False
            response.message = f"{what}: another move, probe or home is running (wait for it, or stop it)"
            return response
        try:
            return run()
        finally:
            self._motion.release()

    def _home(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return self._alone(response, "home", lambda: self._call(response, lambda: self.driver.home(wait=True)))

    def _stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.follower.stop()
        return self._call(response, lambda: self.driver.stop().wait(STOP_REPLY_TIMEOUT_S))

    # ---- trajectories ----
    def _on_joint_trajectory(self, msg: JointTrajectory) -> None:
        self._follow("joint trajectory", lambda: self.joint_path(msg))

    def joint_path(self, msg: JointTrajectory) -> trajectory.TimedPath:
        """The path of a JointTrajectory message, checked whole (``TrajectoryError``)."""
        points = msg.points
        velocities = [p.velocities for p in points] if points and all(len(p.velocities) for p in points) else None
        return trajectory.joint_path(self.driver.model, list(msg.joint_names), [list(p.positions) for p in points],
                                     velocities, [_seconds(p.time_from_start) for p in points], self._readings(),
                                     self.joint_prefix)

    def _on_cartesian_path(self, msg: CartesianPath) -> None:
        if len(msg.points) != len(msg.time_from_start):
            self._refuse("cartesian path", f"{len(msg.points)} points but {len(msg.time_from_start)} times")
            return
        state = self.driver.state
        self._follow("cartesian path", lambda: trajectory.cartesian_path(
            self.driver.model, [(p.x * 1000.0, p.y * 1000.0, p.z * 1000.0) for p in msg.points],
            [_seconds(d) for d in msg.time_from_start], (state.x_mm, state.y_mm, state.z_mm)))

    def _readings(self) -> tuple[float, float, float]:
        state = self.driver.state
        if not state.valid:
            raise SwiftproError("the arm has not reported its angles yet")
        return state.base_deg, state.left_deg, state.right_deg

    def _follow(self, what: str, make_path) -> None:
        """Check the whole trajectory, then follow it (replacing a running one); a refusal is said
        on the progress topic and the log."""
        try:
            self.start_path(make_path())
        except (CommandError, SwiftproError, ValueError) as error:
            self._refuse(what, str(error))

    def start_path(self, path: trajectory.TimedPath):
        """Follow a checked path (replacing a running one); the job. ``SwiftproError`` while a
        waited motion runs."""
        if self._motion.locked():
            raise SwiftproError("a move, probe or home is running (wait for it, or stop it)")
        job = self.follower.follow(path)
        self._on_target(path.points[-1])
        return job

    def _refuse(self, what: str, reason: str) -> None:
        self.get_logger().error(f"{what} refused: {reason}")
        self.progress.publish(TrajectoryProgress(state=Outcome.ABORTED.value, message=f"refused: {reason}"))

    def _on_progress(self, progress: Progress) -> None:
        """From the link's reader thread (reports) or the stream's."""
        msg = TrajectoryProgress(state=progress.outcome.value, message=progress.message,
                                 elapsed=progress.elapsed_s, duration=progress.duration_s,
                                 tracking_error=progress.tracking_error_mm / 1000.0,
                                 path_deviation=progress.path_deviation_mm / 1000.0, lateness=progress.lateness_s,
                                 unconfirmed_moves=progress.unconfirmed_moves)
        msg.desired.x, msg.desired.y, msg.desired.z = (v / 1000.0 for v in progress.desired_mm)
        msg.actual.x, msg.actual.y, msg.actual.z = (v / 1000.0 for v in progress.actual_mm)
        msg.header.stamp = self.get_clock().now().to_msg()
        quietly(self.get_logger(), "publishing trajectory progress", lambda: self.progress.publish(msg),
                self.context.ok)

    def _move_to(self, request: MoveTo.Request, response: MoveTo.Response) -> MoveTo.Response:
        return self._alone(response, "move_to", lambda: self._move_to_alone(request, response))

    def _move_to_alone(self, request: MoveTo.Request, response: MoveTo.Response) -> MoveTo.Response:
        speed = request.speed_mm_per_min or self.speed
        try:
            self.driver.move_to(request.x, request.y, request.z, speed, wait=True, timeout_s=request.timeout_s or None,
                                uncorrected=request.uncorrected)
            response.x, response.y, response.z = (float(v) for v in self.driver.reached_point())
            response.success, response.message = True, "motion finished"
        except (CommandError, SwiftproError, ValueError) as error:
            response.success, response.message = False, str(error)
            self.get_logger().error(f"move_to ({request.x}, {request.y}, {request.z}): {error}")
        return response

    def _probe(self, request: Probe.Request, response: Probe.Response) -> Probe.Response:
        return self._alone(response, "probe", lambda: self._probe_alone(request, response))

    def _probe_alone(self, request: Probe.Request, response: Probe.Response) -> Probe.Response:
        try:
            probed = self.driver.probe(request.x, request.y, request.z_start, request.max_depth_mm or PROBE_DEPTH_MM,
                                       request.speed_mm_per_min or PROBE_SPEED_MM_MIN)
        except (CommandError, SwiftproError, ValueError) as error:
            response.success, response.message = False, str(error)
            self.get_logger().error(f"probe at ({request.x}, {request.y}) from z {request.z_start}: {error}")
            return response
        response.base_deg, response.left_deg, response.right_deg = probed.angles_deg
        response.x_mm, response.y_mm, response.z_mm = probed.point_mm
        response.success = True
        response.message = f"touched at commanded z {probed.z_commanded_mm:.2f} mm"
        return response


def _seconds(duration) -> float:
    """A builtin_interfaces/Duration in seconds."""
    return duration.sec + duration.nanosec * 1e-9
