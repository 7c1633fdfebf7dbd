"""`swiftpro`: what a user does with a running arm, from the command line, over ROS 2.

Every subcommand speaks to the running driver (and the recorder and calibration nodes) through
their topics and services; ``--ns`` picks the arm's namespace. Exit code 0 on success, 2 with one
line on stderr on any failure.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from swiftpro_calibration.collecting import Settling
from swiftpro_ros.arguments import split_ros_args
from swiftpro_ros.processes import ending_within, interruption_point, signals_held, stop_like_ctrl_c

if TYPE_CHECKING:
    from swiftpro_calibration.collecting import CollectionFolder, PlanRow

SERVICE_WAIT_S = 10.0  # s to find a node's service or topic: discovery takes a second or two
NOTICE_AFTER_S = 3.0  # a wait that may last over 10 s says on stderr, after this long, what it waits for
PROBE_TIME_S = 120.0  # a probe's staircase can take this long (150 mm at the slow feed)
MOVE_ANSWER_S = 600.0 + 10.0  # the driver answers a move within its move_timeout (600 s at most)
STOP_TIMEOUT_S = 5.0  # the stop on Ctrl-C: the driver answers it within a second
SAME_POSE_DEG = 0.3  # a hole whose angles are this close to the last hole's was not seated anew
GRAPH_QUIET_S = 2.5  # s without a new node, topic or service before the graph counts as discovered
DRIVER = "swiftpro_driver"
MOVING = ("move", "home", "probe", "path", "circle", "collect", "check")  # Ctrl-C stops the arm in these
INTERRUPT_HELP = "Ctrl-C (or SIGTERM) stops the arm (swiftpro_driver/stop) and exits 130."


class CommandFailed(Exception):
    """One line for stderr, exit code 2."""


def _name(ns: str, name: str) -> str:
    """``name`` in the namespace ``ns`` ("" or "/" for none); an absolute name stays as it is."""
    if name.startswith("/"):
        return name
    ns = ns.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


def _runs_it(service: str) -> str:
    """Which process serves ``service``, for a hint when nobody answers."""
    if f"/{DRIVER}/" in service:
        return "is the driver (swiftpro_bringup) running?"
    if "/swiftpro_calibration_node/" in service:
        return "is swiftpro_calibration_node running?"
    node = service.rsplit("/", 2)[-2] if service.count("/") >= 2 else service
    return f"is {node} running?"


class Session:
    """One rclpy node for the command's life; every wait has a timeout, and one that may last over
    ``SERVICE_WAIT_S`` says on stderr what it waits for after ``NOTICE_AFTER_S`` (unless ``quiet``)."""

    def __init__(self, ros_args: list[str], command: str = "") -> None:
        import rclpy
        from rclpy.node import Node

        self.rclpy = rclpy
        from rclpy.signals import SignalHandlerOptions

        # Without rclpy's handlers Ctrl-C is a KeyboardInterrupt where the command is (rclpy's
        # would shut the context down under a running collection instead).
        rclpy.init(args=["swiftpro", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("swiftpro_command")
        self.command = command
        self.quiet = False

    def close(self, code: int = 0) -> None:
        """Shut rclpy down; ``code``: the exit code should that hang (``processes.ending_within``)."""
        with ending_within(f"swiftpro {self.command}".strip(), code=code):
            self.node.destroy_node()
            self.rclpy.try_shutdown()

    def spin_until(self, done: Callable[[], bool], timeout_s: float, what: str) -> None:
        start = time.monotonic()
        deadline, noticed = start + timeout_s, self.quiet or timeout_s <= SERVICE_WAIT_S
        while not done():
            now = time.monotonic()
            if now > deadline:
                raise CommandFailed(f"no {what} within {timeout_s:g} s")
            if not noticed and now - start > NOTICE_AFTER_S:
                noticed = True
                print(f"swiftpro {self.command}: waiting for {what} (up to {timeout_s:g} s in all)",
                      file=sys.stderr, flush=True)
            self.spin_once(0.05)

    def spin_once(self, timeout_s: float) -> None:
        """One turn of rclpy, and the place where Ctrl-C or SIGTERM is raised (see ``main``)."""
        interruption_point()
        self.rclpy.spin_once(self.node, timeout_sec=timeout_s)

    def call(self, kind: Any, name: str, request: Any, timeout_s: float) -> Any:
        client = self.node.create_client(kind, name)
        try:
            self.spin_until(client.service_is_ready, min(SERVICE_WAIT_S, timeout_s),
                            f"service {name} ({_runs_it(name)})")
            future = client.call_async(request)
            self.spin_until(future.done, timeout_s, f"reply from {name}")
            return future.result()
        finally:
            self.node.destroy_client(client)


def _answered(response: Any, what: str) -> str:
    if not response.success:
        raise CommandFailed(f"{what}: {response.message}")
    return response.message


# ---- subcommands ----
def cmd_state(session: Session, args: argparse.Namespace) -> None:
    from swiftpro_msgs.msg import SwiftproState
    from swiftpro_ros.nodes.echo_node import format_state

    seen: list[SwiftproState] = []
    session.node.create_subscription(SwiftproState, _name(args.ns, "SwiftproState_topic"), seen.append, 10)
    printed = 0
    while printed < args.count:
        session.spin_until(lambda: len(seen) > printed, args.timeout, "SwiftproState_topic message")
        msg = seen[printed]
        if args.json:
            print(json.dumps({"base_deg": msg.motor_angle1, "left_deg": msg.motor_angle2, "right_deg": msg.motor_angle3,
                              "wrist_deg": msg.motor_angle4, "x_mm": msg.x, "y_mm": msg.y, "z_mm": msg.z,
                              "pump": bool(msg.pump), "attached": bool(msg.swiftpro_status),
                              "gripper": bool(msg.gripper)}), flush=True)
        else:
            print(format_state(msg), flush=True)
        printed += 1


def cmd_move(session: Session, args: argparse.Namespace) -> None:
    from swiftpro_msgs.srv import MoveTo

    request = MoveTo.Request(x=args.x, y=args.y, z=args.z, speed_mm_per_min=args.speed or 0.0,
                             timeout_s=args.timeout or 0.0)
    response = session.call(MoveTo, _name(args.ns, f"{DRIVER}/move_to"), request, _move_answer_s(args))
    _answered(response, f"move to ({args.x:g}, {args.y:g}, {args.z:g})")
    print(f"reached x={response.x:.2f} y={response.y:.2f} z={response.z:.2f} mm")


def cmd_probe(session: Session, args: argparse.Namespace) -> None:
    from swiftpro_msgs.srv import Probe

    request = Probe.Request(x=args.x, y=args.y, z_start=args.z_start, max_depth_mm=args.depth,
                            speed_mm_per_min=args.speed or 0.0)
    response = session.call(Probe, _name(args.ns, f"{DRIVER}/probe"), request, args.timeout)
    _answered(response, f"probe at ({args.x:g}, {args.y:g})")
    print(f"touched: angles B={response.base_deg:.2f} L={response.left_deg:.2f} R={response.right_deg:.2f} deg, "
          f"tool x={response.x_mm:.2f} y={response.y_mm:.2f} z={response.z_mm:.2f} mm ({response.message})")


def _move_answer_s(args: argparse.Namespace) -> float:
    """How long to wait for the driver's answer to a move: its --timeout and line time, or as long
    as the driver may let a move run (it stops and fails it at its own deadline)."""
    return args.timeout + 10.0 if args.timeout else MOVE_ANSWER_S


def read_path_csv(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and tool points (mm) from a CSV with a header ``t_s,x_mm,y_mm,z_mm``."""
    import csv

    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as error:
        raise CommandFailed(f"cannot read {path}: {error.strerror}") from None
    columns = ("t_s", "x_mm", "y_mm", "z_mm")
    if not rows or any(c not in rows[0] for c in columns):
        raise CommandFailed(f"{path}: needs a header with {', '.join(columns)} and one row per point")
    try:
        table = np.array([[float(r[c]) for c in columns] for r in rows])
    except (TypeError, ValueError):
        raise CommandFailed(f"{path}: every t_s, x_mm, y_mm, z_mm must be a number") from None
    return table[:, 0], table[:, 1:]


def circle_path(centre_mm: tuple[float, float, float], radius_mm: float, speed_mm_s: float, turns: float,
                ramp_s: float = 0.3, period_s: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """A horizontal circle from the point at +x of its centre, at ``speed_mm_s`` with ramps in and out."""
    if radius_mm <= 0 or speed_mm_s <= 0 or turns <= 0:
        raise CommandFailed("--radius, --speed and --turns must be positive")
    length = 2 * np.pi * radius_mm * turns
    total = length / speed_mm_s + ramp_s
    t = np.append(np.arange(0.0, total, period_s), total)
    s = np.clip(np.where(t < ramp_s, speed_mm_s * t ** 2 / (2 * ramp_s),
                         np.where(t > total - ramp_s, length - speed_mm_s * (total - t) ** 2 / (2 * ramp_s),
                                  speed_mm_s * (t - ramp_s / 2))), 0.0, length)
    a = s / radius_mm
    x, y, z = centre_mm
    return t, np.stack([x + radius_mm * np.cos(a), y + radius_mm * np.sin(a), np.full_like(a, z)], axis=1)


def cmd_path(session: Session, args: argparse.Namespace) -> None:
    if args.command == "circle":
        times, points = circle_path((args.x, args.y, args.z), args.radius, args.speed, args.turns)
    else:
        times, points = read_path_csv(args.file)
    follow_path(session, args, times, points)


def follow_path(session: Session, args: argparse.Namespace, times: np.ndarray, points_mm: np.ndarray) -> None:
    """Send the path to the driver (swiftpro_driver/cartesian_path) and wait for its end, saying how it went."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Point

    from swiftpro_msgs.msg import CartesianPath, TrajectoryProgress

    progress: list[TrajectoryProgress] = []
    progress_topic = _name(args.ns, f"{DRIVER}/trajectory_progress")
    session.node.create_subscription(TrajectoryProgress, progress_topic, progress.append, 50)
    publisher = session.node.create_publisher(CartesianPath, _name(args.ns, f"{DRIVER}/cartesian_path"), 10)
    session.spin_until(lambda: publisher.get_subscription_count() > 0, args.timeout,
                       f"the driver's {DRIVER}/cartesian_path subscription")
    msg = CartesianPath(points=[Point(x=p[0] / 1000.0, y=p[1] / 1000.0, z=p[2] / 1000.0) for p in points_mm],
                        time_from_start=[Duration(sec=int(t), nanosec=int(round((t % 1.0) * 1e9)) % 1_000_000_000)
                                         for t in times])
    session.spin_until(lambda: session.node.count_publishers(progress_topic) > 0, args.timeout,
                       f"the driver's {progress_topic}")
    publisher.publish(msg)
    session.spin_until(lambda: any(m.state != "running" for m in progress), float(times[-1]) + args.timeout,
                       "the end of the path (trajectory_progress)")
    final = next(m for m in progress if m.state != "running")
    running = [m for m in progress if m.state == "running"]
    if final.state != "succeeded":
        if "from the tool at time 0" in final.message:  # the driver's words are for a trajectory's author
            x, y, z = points_mm[0]
            first = ("the circle starts at its +x point" if args.command == "circle"
                     else "the path's first row (t_s 0) is")
            raise CommandFailed(f"{first} ({x:g}, {y:g}, {z:g}) mm, "
                                f"{final.message.split('starts ')[1].split(' from')[0]} "
                                f"from the tool: swiftpro move {x:g} {y:g} {z:g} first"
                                + ("" if args.command == "circle" else ", or give that row a time to get there"))
        raise CommandFailed(f"the path {final.state}: {final.message}")
    if running:
        deviation = 1000.0 * np.sqrt(np.mean([m.path_deviation ** 2 for m in running]))
        late = 1000.0 * np.mean([m.lateness for m in running])
        print(f"followed {times[-1]:.2f} s: RMS deviation from the path {deviation:.2f} mm, lateness {late:+.0f} ms "
              f"(by the arm's reports)")
    else:
        print(f"followed {times[-1]:.2f} s")


def _trigger(service: str, what: str) -> Callable[[Session, argparse.Namespace], None]:
    def run(session: Session, args: argparse.Namespace) -> None:
        from std_srvs.srv import Trigger

        response = session.call(Trigger, _name(args.ns, f"{DRIVER}/{service}"), Trigger.Request(), args.timeout)
        print(_answered(response, what))
    return run


def _switch(service: str, value: bool | None, what: str) -> Callable[[Session, argparse.Namespace], None]:
    """A ``SetBool`` service; ``value`` None: from the ``state`` argument (on/off, close/open)."""
    def run(session: Session, args: argparse.Namespace) -> None:
        from std_srvs.srv import SetBool

        data = value if value is not None else args.state in ("on", "close")
        response = session.call(SetBool, _name(args.ns, f"{DRIVER}/{service}"), SetBool.Request(data=data),
                                args.timeout)
        print(_answered(response, what))
    return run


def cmd_wrist(session: Session, args: argparse.Namespace) -> None:
    from swiftpro_msgs.msg import Angle4th

    if not 0.0 <= args.degrees <= 180.0:
        raise CommandFailed(f"wrist angle {args.degrees:g} deg is outside 0..180")
    publisher = session.node.create_publisher(Angle4th, _name(args.ns, "angle4th_topic"), 10)
    session.spin_until(lambda: publisher.get_subscription_count() > 0, SERVICE_WAIT_S,
                       "subscriber of angle4th_topic (is the driver running?)")
    publisher.publish(Angle4th(angle4th=args.degrees))
    from rclpy.duration import Duration

    if not publisher.wait_for_all_acked(Duration(seconds=5)):  # reliable: the driver has it
        raise CommandFailed("the driver did not take the wrist angle within 5 s")
    print(f"wrist set to {args.degrees:g} deg")


# ---- parameters ----
def _parameter_value(value: Any) -> Any:
    from rcl_interfaces.msg import ParameterType

    kinds = {ParameterType.PARAMETER_BOOL: "bool_value", ParameterType.PARAMETER_INTEGER: "integer_value",
             ParameterType.PARAMETER_DOUBLE: "double_value", ParameterType.PARAMETER_STRING: "string_value",
             ParameterType.PARAMETER_BYTE_ARRAY: "byte_array_value",
             ParameterType.PARAMETER_BOOL_ARRAY: "bool_array_value",
             ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array_value",
             ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
             ParameterType.PARAMETER_STRING_ARRAY: "string_array_value"}
    if value.type not in kinds:
        return None
    got = getattr(value, kinds[value.type])
    return list(got) if not isinstance(got, (bool, int, float, str)) else got


def _typed(text: str, current: Any) -> Any:
    """The command line's text as the parameter's type (a float takes a whole number: 3000)."""
    from rcl_interfaces.msg import ParameterType, ParameterValue

    value = ParameterValue()
    try:
        if current.type == ParameterType.PARAMETER_DOUBLE:
            value.type, value.double_value = ParameterType.PARAMETER_DOUBLE, float(text)
        elif current.type == ParameterType.PARAMETER_INTEGER:
            value.type, value.integer_value = ParameterType.PARAMETER_INTEGER, int(text)
        elif current.type == ParameterType.PARAMETER_BOOL:
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            value.type, value.bool_value = ParameterType.PARAMETER_BOOL, text.lower() in ("true", "1")
        else:
            value.type, value.string_value = ParameterType.PARAMETER_STRING, text
    except ValueError:
        raise CommandFailed(f"{text!r} is not a value of the parameter's type") from None
    return value


def cmd_param(session: Session, args: argparse.Namespace) -> None:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

    node = _name(args.ns, args.node)
    if args.action == "list":
        response = session.call(ListParameters, f"{node}/list_parameters", ListParameters.Request(), args.timeout)
        print("\n".join(sorted(response.result.names)))
        return
    if not args.name:
        raise CommandFailed(f"param {args.action} needs a parameter name")
    got = session.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=[args.name]), args.timeout)
    from rcl_interfaces.msg import ParameterType

    if not got.values or got.values[0].type == ParameterType.PARAMETER_NOT_SET:
        raise CommandFailed(f"{node} has no parameter {args.name}")
    if args.action == "get":
        print(_parameter_value(got.values[0]))
    elif args.action == "describe":
        described = session.call(DescribeParameters, f"{node}/describe_parameters",
                                 DescribeParameters.Request(names=[args.name]), args.timeout)
        d = described.descriptors[0]
        ranges = [f"{r.from_value:g}..{r.to_value:g}" for r in (*d.floating_point_range, *d.integer_range)]
        print(f"{args.name}: {d.description}" + (f" (range {', '.join(ranges)})" if ranges else "")
              + (" (read only)" if d.read_only else ""))
    else:
        if args.value is None:
            raise CommandFailed("param set needs a value")
        request = SetParameters.Request(parameters=[Parameter(name=args.name, value=_typed(args.value, got.values[0]))])
        result = session.call(SetParameters, f"{node}/set_parameters", request, args.timeout).results[0]
        if not result.successful:
            raise CommandFailed(f"{node} refused {args.name} = {args.value}: {result.reason}")
        print(f"{args.name} = {args.value}")


def cmd_calibrate(session: Session, args: argparse.Namespace) -> None:
    from swiftpro_msgs.srv import Calibrate

    # Paths as the user means them, from here: the node runs in a folder of its own.
    request = Calibrate.Request(dataset=str(Path(args.dataset).resolve()) if args.dataset else "",
                                output=str(Path(args.out).resolve()) if args.out else "",
                                identify_tracker_frame=args.tracker_frame, robust=args.robust)
    response = session.call(Calibrate, _name(args.ns, "swiftpro_calibration_node/calibrate"), request, args.timeout)
    print(_answered(response, "calibration"))


def cmd_collect(session: Session, args: argparse.Namespace) -> None:
    from swiftpro_calibration.collecting import CollectionFolder, read_plan_rows
    from swiftpro_calibration.errors import CalibrationError

    try:
        rows = read_plan_rows(args.plan)
        folder = CollectionFolder(args.out, Path(args.plan).read_text())
    except CalibrationError as error:
        raise CommandFailed(str(error)) from None
    except OSError as error:
        raise CommandFailed(f"cannot use {args.out}: {error.strerror}") from None
    with folder:
        try:
            _collect(session, args, rows, folder)
        except OSError as error:  # poses.csv could not be written (disk full, read-only): what is there is whole
            raise CommandFailed(f"cannot write into {args.out}: {error.strerror}") from None


def _collect(session: Session, args: argparse.Namespace, rows: list[PlanRow], folder: CollectionFolder) -> None:
    from geometry_msgs.msg import PointStamped, PoseWithCovarianceStamped
    from std_srvs.srv import SetBool

    from swiftpro_calibration.collecting import Reading, Settling, progress_line, settled_reading, still_angles
    from swiftpro_calibration.data import upper_of
    from swiftpro_calibration.recording import RecordingWriter
    from swiftpro_msgs.msg import Angle4th, SwiftproState
    from swiftpro_msgs.srv import MoveTo, Probe, SeatTip

    total = len(rows)
    # Holes last: they are seated by hand with the motors off, the rest needs them on.
    todo = sorted((k for k in range(total) if k not in folder.done), key=lambda k: rows[k].kind == "hole")
    if not todo:
        print(f"all {total} poses of {args.plan} are recorded in {args.out}/poses.csv already")
        return
    if folder.done:
        print(f"resuming: {len(folder.done)} of {total} poses recorded in {args.out} already")
    tracker_topic = _name(args.ns, args.tracker_topic)
    session.quiet = True  # its progress line says what it is doing
    settling = Settling(window_s=args.window, drift_mm=args.drift)
    node, clock = session.node, session.node.get_clock()
    angles: list[tuple[float, float, float, float]] = []
    points: list[tuple[float, float, float, float]] = []
    if any(rows[k].kind == "point" for k in todo):
        session.spin_until(lambda: node.count_publishers(tracker_topic) > 0, SERVICE_WAIT_S,
                           f"publisher of {tracker_topic} (is the tracker running?)")
    marker_topic = _name(args.ns, args.marker_topic)
    markers: list[tuple[float, PoseWithCovarianceStamped]] = []
    wrist = node.create_publisher(Angle4th, _name(args.ns, "angle4th_topic"), 10)
    if any(rows[k].kind == "view" for k in todo):
        session.spin_until(lambda: node.count_publishers(marker_topic) > 0, SERVICE_WAIT_S,
                           f"publisher of {marker_topic} (is swiftpro_camera running?)")
    bag = folder.new_bag()
    writer = RecordingWriter(bag)

    def on_state(msg: SwiftproState) -> None:
        stamp = clock.now().nanoseconds  # the maker's message has no header: stamped on arrival
        writer.write_state(stamp, (msg.motor_angle1, msg.motor_angle2, msg.motor_angle3, msg.motor_angle4),
                           (msg.x, msg.y, msg.z))
        angles.append((stamp * 1e-9, msg.motor_angle1, msg.motor_angle2, msg.motor_angle3))

    def on_point(msg: PointStamped) -> None:
        writer.write_point(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                           (msg.point.x, msg.point.y, msg.point.z), msg.header.frame_id)
        points.append((now(), msg.point.x * 1e3, msg.point.y * 1e3, msg.point.z * 1e3))

    def now() -> float:
        return clock.now().nanoseconds * 1e-9

    def wait_for(reading_of: Callable[[float], Reading | None], what: str) -> Reading:
        """Fresh samples from now until ``reading_of(since)`` gives a reading."""
        since = now()
        angles.clear()
        points.clear()
        got: list[Reading] = []

        def ready() -> bool:
            reading = reading_of(since)
            if reading is not None:
                got.append(reading)
            return reading is not None
        session.spin_until(ready, args.settle_timeout, what)
        return got[0]

    def tracked(since: float) -> Reading | None:
        return settled_reading(np.array(angles).reshape(-1, 4), np.array(points).reshape(-1, 4), since, now(), settling)

    def held(since: float) -> Reading | None:
        still = still_angles(np.array(angles).reshape(-1, 4), since, now(), settling)
        return None if still is None else Reading(still, None)

    def on_marker(msg: PoseWithCovarianceStamped) -> None:
        markers.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, msg))
        del markers[:-20]

    def viewed(row: PlanRow) -> Reading:
        """The wrist turned, the arm still, then the first marker pose of a picture taken after."""
        wrist.publish(Angle4th(angle4th=float(row.wrist_deg)))
        turned = now() + args.wrist_settle
        session.spin_until(lambda: now() >= turned, args.wrist_settle + 5.0, "the wrist's turn")
        still = wait_for(held, "still arm")
        taken = now()
        session.spin_until(lambda: any(t >= taken for t, _ in markers), args.settle_timeout,
                           f"the marker on {marker_topic} (in the picture, facing the camera, sharp?)")
        stamp, msg = next((t, m) for t, m in markers if t >= taken)
        position = msg.pose.pose.position
        centre = np.array([position.x, position.y, position.z]) * 1000.0
        covariance = np.array(msg.pose.covariance).reshape(6, 6)[:3, :3] * 1e6
        return Reading(still.angles_deg, None, (centre, upper_of(covariance[None])[0]), stamp)

    def attach(on: bool) -> None:
        _answered(session.call(SetBool, _name(args.ns, f"{DRIVER}/attach"), SetBool.Request(data=on), SERVICE_WAIT_S),
                  "attach" if on else "detach")

    failed: list[tuple[int, str]] = []
    started, recorded, detached = time.monotonic(), 0, False
    last_hole: np.ndarray | None = None

    def ask(prompt: str) -> None:
        """Wait for the user's Enter; a closed input (no terminal) is no answer."""
        print(("\n" if sys.stdout.isatty() else "") + prompt, flush=True)
        if not sys.stdin.readline():
            raise CommandFailed("the input is closed: holes need a terminal to press Enter in (or --seat-service)")

    def show(line: str, last: bool = False) -> None:
        """On a terminal one line redrawn; else one line per pose (a log)."""
        if sys.stdout.isatty():
            print("\r" + line, end="\n" if last else "", flush=True)
        else:
            print(line, flush=True)
    state_subscription = node.create_subscription(SwiftproState, _name(args.ns, "SwiftproState_topic"), on_state, 50)
    point_subscription = node.create_subscription(PointStamped, tracker_topic, on_point, 200)
    marker_subscription = node.create_subscription(PoseWithCovarianceStamped, marker_topic, on_marker, 20)
    try:
        for k in todo:
            row = rows[k]
            show(progress_line(total - len(todo) + recorded, total, time.monotonic() - started, recorded))
            try:
                if row.kind in ("point", "view"):
                    x, y, z = row.target_mm
                    # Collect: uncorrected, a plan's poses are the firmware's (its angles chosen for
                    # what they show), whatever calibration the driver holds now. Check: corrected.
                    response = session.call(MoveTo, _name(args.ns, f"{DRIVER}/move_to"),
                                            MoveTo.Request(x=x, y=y, z=z, speed_mm_per_min=args.speed or 0.0,
                                                           timeout_s=args.timeout or 0.0,
                                                           uncorrected=not args.corrected),
                                            _move_answer_s(args))
                    _answered(response, row.describe())
                    reading = viewed(row) if row.kind == "view" \
                        else wait_for(tracked, "still arm and settled measurement")
                elif row.kind == "contact":
                    x, y, z = row.target_mm
                    # The driver's own move timeout bounds the probe; this one must not end first.
                    response = session.call(Probe, _name(args.ns, f"{DRIVER}/probe"),
                                            Probe.Request(x=x, y=y, z_start=z, max_depth_mm=args.depth),
                                            (args.timeout or 0.0) + PROBE_TIME_S)
                    _answered(response, row.describe())
                    reading = Reading(np.array([response.base_deg, response.left_deg, response.right_deg]), None)
                else:
                    if not detached:
                        if not args.seat_service:  # nobody may be holding the arm after the unattended part
                            ask("hold the arm: Enter releases its motors")
                        detached = True  # from here on, attach again at the end whatever happens
                        attach(False)
                    if args.seat_service:  # the simulator's hand
                        request = SeatTip.Request(placement=row.template, grid_x_mm=float(row.grid_mm[0]),
                                                  grid_y_mm=float(row.grid_mm[1]))
                        _answered(session.call(SeatTip, args.seat_service, request, SERVICE_WAIT_S), row.describe())
                    else:
                        ask(f"seat the tip in {row.describe()}, hold it still, press Enter")
                    reading = wait_for(held, "the arm held still in the hole")
                    if last_hole is not None and np.abs(reading.angles_deg - last_hole).max() < SAME_POSE_DEG:
                        raise CommandFailed(f"{row.describe()}: the arm has not moved since the last hole; seat the "
                                            "tip in this one")
                    last_hole = reading.angles_deg
            except CommandFailed as error:
                failed.append((k, str(error)))
                continue
            folder.record(k, reading, row)
            recorded += 1
    except KeyboardInterrupt:
        if sys.stdout.isatty():
            print()
        print(f"swiftpro collect: stopped; {len(folder.done)} of {total} poses are recorded in {args.out}/poses.csv "
              "(complete); the same command resumes", file=sys.stderr)
        raise
    finally:
        if detached:  # motors on again where the hand left the arm (the driver reads the encoders first)
            try:
                attach(True)
            except (CommandFailed, KeyboardInterrupt):
                print("swiftpro collect: could not attach the motors again: swiftpro attach", file=sys.stderr)
        node.destroy_subscription(state_subscription)
        node.destroy_subscription(point_subscription)
        node.destroy_subscription(marker_subscription)
        node.destroy_publisher(wrist)
        writer.close()
    show(progress_line(len(folder.done), total, time.monotonic() - started, recorded), last=True)
    if failed:
        numbers = ", ".join(str(k + 1) for k, _ in failed[:5]) + (", ..." if len(failed) > 5 else "")
        raise CommandFailed(f"{len(failed)} of {len(todo)} poses failed (plan rows {numbers}: {failed[0][1]}); "
                            f"{len(folder.done)} recorded; the same command retries the rest")
    print(f"recorded {len(folder.done)} poses: {Path(args.out) / 'poses.csv'} (recording {bag})")


def cmd_pick_pixel(session: Session, args: argparse.Namespace) -> None:
    """Where the camera's pixel is on a surface (``swiftpro_camera``), and the tool there: over it
    first, then down to press it as a contact did."""
    from swiftpro_msgs.srv import MoveTo, PixelToPoint

    response = session.call(PixelToPoint, _name(args.ns, f"{args.camera_node}/pixel_to_point"),
                            PixelToPoint.Request(u=args.u, v=args.v, surface=args.surface), SERVICE_WAIT_S)
    _answered(response, f"pixel ({args.u:g}, {args.v:g})")
    x, y, z = response.x_mm, response.y_mm, response.z_mm
    for height, what in ((z + args.above, "over it"), (z, "on it")):
        request = MoveTo.Request(x=x, y=y, z=height, speed_mm_per_min=args.speed or 0.0,
                                 timeout_s=args.timeout or 0.0)
        _answered(session.call(MoveTo, _name(args.ns, f"{DRIVER}/move_to"), request, _move_answer_s(args)),
                  f"move {what} ({x:.2f}, {y:.2f}, {height:.2f})")
    print(f"tool at pixel ({args.u:g}, {args.v:g}): x={x:.2f} y={y:.2f} z={z:.2f} mm on {args.surface or 'table'} "
          f"(+-{response.sigma_mm:.2f} mm from the camera's pose)")


def cmd_check(session: Session, args: argparse.Namespace) -> None:
    import tempfile

    from swiftpro_calibration.checking import CalibrationFrame, check_poses, rms_mm, summary
    from swiftpro_calibration.collecting import CollectionFolder, PlanRow, read_plan_rows
    from swiftpro_calibration.errors import CalibrationError
    from swiftpro_calibration.setups import Setups
    from swiftpro_ros.driver.model import ArmModel
    from swiftpro_ros.errors import SwiftproError
    from swiftpro_ros.kinematics.firmware import Mode

    if bool(args.plan) == bool(args.target):
        raise CommandFailed("give a plan CSV or --target X Y Z (one or more), not both")
    calibration, mode = args.calibration, 0
    if calibration is None or not args.plan:
        calibration_parameter, mode = _driver_parameters(session, args.ns, ("calibration_file", "mode"))
        calibration = calibration if calibration is not None else calibration_parameter
    try:
        if args.plan:
            plan_text = Path(args.plan).read_text()
            rows = read_plan_rows(args.plan)
        else:
            plan_text = "x_mm,y_mm,z_mm\n" + "".join(f"{x!r},{y!r},{z!r}\n" for x, y, z in args.target)
            rows = [PlanRow("point", np.array(t, dtype=float)) for t in args.target]
        if any(r.kind == "view" for r in rows):
            raise CommandFailed("a camera's views are calibration data, not a check: check with tracker points, "
                                "contacts or holes (or pick at pixels with swiftpro pick-pixel)")
        model = ArmModel.from_file(Mode(int(mode)), calibration or None)
        frame = CalibrationFrame.load(calibration)
        setups = Setups.load(args.surfaces) if args.surfaces else None
        if setups is None and any(r.kind != "point" for r in rows):
            raise CommandFailed("contacts and holes are checked against their surfaces: give --surfaces")
        out = args.out or tempfile.mkdtemp(prefix="swiftpro-check-")
        folder = CollectionFolder(out, plan_text)
    except (CalibrationError, SwiftproError) as error:
        raise CommandFailed(str(error)) from None
    except OSError as error:
        raise CommandFailed(f"cannot read or write {error.filename}: {error.strerror}") from None
    args.out = out
    print(f"checking {'the calibration ' + calibration if calibration else 'the firmware model (no calibration)'} "
          f"at {len(rows)} poses", flush=True)
    failed: CommandFailed | None = None
    with folder:
        try:
            _collect(session, args, rows, folder)
        except CommandFailed as error:  # some poses failed: the others are still reported
            failed = error
        try:
            checked = check_poses(rows, folder.rows, model.tool_point, frame, setups)
        except CalibrationError as error:
            raise CommandFailed(str(error)) from None
    for pose in checked:
        print(pose.line())
    for line in summary(checked):
        print(line)
    if failed is not None:
        raise failed
    if args.max_error is not None:
        worst = max((rms_mm(checked, kind) for kind in ("point", "contact", "hole")
                     if any(c.kind == kind for c in checked)), default=0.0)
        if worst > args.max_error:
            raise CommandFailed(f"the calibration does not hold: RMS {worst:.3f} mm "
                                f"above --max-error {args.max_error:g} mm")


def _driver_parameters(session: Session, ns: str, names: tuple[str, ...]) -> list[Any]:
    from rcl_interfaces.srv import GetParameters

    got = session.call(GetParameters, _name(ns, f"{DRIVER}/get_parameters"), GetParameters.Request(names=list(names)),
                       SERVICE_WAIT_S)
    if len(got.values) != len(names):
        raise CommandFailed(f"the driver did not give its parameters {', '.join(names)}")
    return [_parameter_value(v) for v in got.values]


def cmd_graph(session: Session, args: argparse.Namespace) -> None:
    # Discovery takes a moment: until some other node shows, then until QUIET_S bring nothing new
    # (at most --wait in all). Under load another process's topics can show a second after its node.
    deadline = time.monotonic() + args.wait
    others = lambda: [n for n in session.node.get_node_names() if n != "swiftpro_command"]  # noqa: E731
    while time.monotonic() < deadline and not others():
        session.spin_once(0.1)
    seen, quiet_since = None, time.monotonic()
    while time.monotonic() < deadline and time.monotonic() - quiet_since < GRAPH_QUIET_S:
        session.spin_once(0.1)
        now = (len(session.node.get_node_names()), len(session.node.get_service_names_and_types()),
               len(session.node.get_topic_names_and_types()))
        if now != seen:
            seen, quiet_since = now, time.monotonic()
    prefix = _name(args.ns, "").rstrip("/")
    nodes = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in session.node.get_node_names_and_namespaces()
                   if n != "swiftpro_command" and (f"{ns.rstrip('/')}/{n}".startswith(prefix + "/") or not prefix))
    topics = sorted((n, t) for n, t in session.node.get_topic_names_and_types()
                    if n.startswith(prefix + "/") or not prefix)
    services = sorted(n for n, _ in session.node.get_service_names_and_types()
                      if (n.startswith(prefix + "/") or not prefix) and "/swiftpro_command/" not in n
                      and not n.rsplit("/", 1)[-1].endswith(("_parameters", "_parameter_types", "_type_description",
                                                              "_parameters_atomically")))
    print("nodes:\n" + "".join(f"  {n}\n" for n in nodes) + "topics:\n"
          + "".join(f"  {n} [{', '.join(t)}]\n" for n, t in topics) + "services:\n"
          + "".join(f"  {n}\n" for n in services), end="")


def _positive(what: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, not {text!r}") from None
        if not (value > 0 and np.isfinite(value)):
            raise argparse.ArgumentTypeError(f"{what} must be positive, not {text}")
        return value
    return parse


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, not {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be 1 or more, not {value}")
    return value


def _speed(text: str) -> float:
    from swiftpro_ros.driver.core import check_speed
    from swiftpro_ros.errors import SpeedError

    try:
        return check_speed(float(text), "--speed")
    except SpeedError as error:  # before ValueError, which it is too
        raise argparse.ArgumentTypeError(str(error)) from None
    except ValueError:
        raise argparse.ArgumentTypeError(f"--speed must be a number, not {text!r}") from None


def _common(timeout_s: float | None, meaning: str) -> argparse.ArgumentParser:
    """--ns and --timeout, made anew for each subcommand: each has its own timeout default."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--ns", default="", help="the arm's namespace (e.g. /arm2); default none")
    common.add_argument("--timeout", type=_positive("--timeout"), default=timeout_s, metavar="S", help=meaning)
    return common


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swiftpro", description=__doc__.splitlines()[0],
                                epilog="Each subcommand's --help gives its defaults. In move, home, probe, path, "
                                       "circle, collect and check: " + INTERRUPT_HELP)
    quick = _common(SERVICE_WAIT_S, f"seconds to wait for the answer (default {SERVICE_WAIT_S:g})")
    moving = _common(None, "seconds the move may take before the driver stops it and fails (default: its own "
                           "duration x1.5 + 5 s, within the driver's move_timeout)")
    speed_help = "average speed of the tool, mm/min, 60..20000 (default the driver's speed parameter, 6000)"
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("state", parents=[_common(5.0, "seconds to wait for each state message (default 5)")],
                       help="the arm's state (SwiftproState_topic), once or several times")
    s.add_argument("--count", type=_count, default=1, help="messages to print (default 1)")
    s.add_argument("--json", action="store_true", help="one JSON object per line (deg, mm)")
    s.set_defaults(run=cmd_state)
    m = sub.add_parser("move", parents=[moving], help="move the tool to X Y Z mm; returns when the motion has finished",
                       epilog=INTERRUPT_HELP)
    for axis in ("x", "y", "z"):
        m.add_argument(axis, type=float, help=f"{axis} of the target, mm (firmware frame)")
    m.add_argument("--speed", type=_speed, help=speed_help)
    m.set_defaults(run=cmd_move)
    path_timeout = _common(10.0, "seconds beyond the path's own duration to wait for its end (default 10)")
    pa_ = sub.add_parser("path", parents=[path_timeout], help="follow a timed tool path: a CSV with t_s,x_mm,y_mm,z_mm "
                         "(straight between the points); returns when it has ended", epilog=INTERRUPT_HELP)
    pa_.add_argument("file", help="the CSV (mm, seconds from the start, firmware frame)")
    pa_.set_defaults(run=cmd_path)
    ci = sub.add_parser("circle", parents=[path_timeout], help="follow a horizontal circle round X Y Z mm, starting "
                        "at its +x point (move there first)", epilog=INTERRUPT_HELP)
    for axis in ("x", "y", "z"):
        ci.add_argument(axis, type=float, help=f"{axis} of the centre, mm (firmware frame)")
    ci.add_argument("--radius", type=_positive("--radius"), default=60.0, help="mm (default 60)")
    ci.add_argument("--speed", type=_positive("--speed"), default=50.0, help="tool speed along it, mm/s (default 50)")
    ci.add_argument("--turns", type=_positive("--turns"), default=1.0, help="how many times round (default 1)")
    ci.set_defaults(run=cmd_path)
    pr = sub.add_parser("probe", parents=[_common(PROBE_TIME_S, f"seconds to wait for the probe's answer (default "
                                                                f"{PROBE_TIME_S:g}: 150 mm at the slow feed)")],
                        help="touch the surface below X Y with the tip switch: down slowly from --z-start until it "
                             "closes, then back up; prints the angles there", epilog=INTERRUPT_HELP)
    pr.add_argument("x", type=float, help="x over the surface, mm (firmware frame)")
    pr.add_argument("y", type=float, help="y over the surface, mm (firmware frame)")
    pr.add_argument("--z-start", type=float, required=True,
                    help="where the descent starts and ends, mm (firmware frame)")
    pr.add_argument("--depth", type=_positive("--depth"), default=40.0, help="how far below --z-start to look, mm "
                                                                            "(default 40)")
    pr.add_argument("--speed", type=_speed, help="the descent's feed, mm/min (default the driver's, 600: slow)")
    pr.set_defaults(run=cmd_probe)
    sub.add_parser("home", parents=[_common(70.0, "seconds to wait for the arm to get there (default 70: the "
                                                  "driver stops a move past its own duration x1.5 + 5 s)")],
                   help="move to the home pose (swiftpro_driver/home)", epilog=INTERRUPT_HELP).set_defaults(
        run=_trigger("home", "home"))
    sub.add_parser("stop", parents=[quick], help="quick stop: ends any move, probe or path within half a second "
                                                 "(swiftpro_driver/stop)").set_defaults(run=_trigger("stop", "stop"))
    sub.add_parser("attach", parents=[quick], help="motors on").set_defaults(run=_switch("attach", True, "attach"))
    sub.add_parser("detach", parents=[quick], help="motors off (move the arm by hand)").set_defaults(
        run=_switch("attach", False, "detach"))
    pump = sub.add_parser("pump", parents=[quick], help="suction pump on or off")
    pump.add_argument("state", choices=("on", "off"))
    pump.set_defaults(run=_switch("pump", None, "pump"))
    gripper = sub.add_parser("gripper", parents=[quick], help="gripper close or open")
    gripper.add_argument("state", choices=("close", "open"))
    gripper.set_defaults(run=_switch("gripper", None, "gripper"))
    w = sub.add_parser("wrist", parents=[quick], help="the wrist servo's angle, degrees 0..180")
    w.add_argument("degrees", type=float)
    w.set_defaults(run=cmd_wrist)
    pa = sub.add_parser("param", parents=[quick], help="list, get, set or describe a node's parameters")
    pa.add_argument("action", choices=("list", "get", "set", "describe"))
    pa.add_argument("node", help="node name, e.g. swiftpro_driver (in --ns)")
    pa.add_argument("name", nargs="?")
    pa.add_argument("value", nargs="?")
    pa.set_defaults(run=cmd_param)
    c = sub.add_parser("calibrate", parents=[_common(300.0, "seconds to wait for the calibration (default 300)")],
                       help="call the calibration node; print its report")
    c.add_argument("dataset", nargs="?", help="pose data (CSV or recording); default the recorder's last recording")
    c.add_argument("--out", help="calibration file to write; default the node's")
    c.add_argument("--tracker-frame", action="store_true", help="also identify the tracker's frame")
    c.add_argument("--robust", action="store_true", help="soft-L1 loss; report outlier poses")
    c.set_defaults(run=cmd_calibrate)
    pp = sub.add_parser("pick-pixel", parents=[moving], help="move the tool to where the camera's pixel U V is on "
                        "the table (or --surface): over it, then down onto it (swiftpro_camera with a calibration)",
                        epilog=INTERRUPT_HELP)
    pp.add_argument("u", type=float, help="pixel column, px, as the picture shows it")
    pp.add_argument("v", type=float, help="pixel row, px")
    pp.add_argument("--surface", default="", help="a surface the calibration fitted (default the table)")
    pp.add_argument("--above", type=_positive("--above"), default=20.0,
                    help="mm over the point to go first (default 20)")
    pp.add_argument("--camera-node", default="swiftpro_camera", help="the camera node's name (default swiftpro_camera)")
    pp.add_argument("--speed", type=_speed, help=speed_help)
    pp.set_defaults(run=cmd_pick_pixel)
    co = sub.add_parser("collect", parents=[moving],
                        help="drive the arm through a plan (swiftpro_calibrate plan) and record each pose: a target "
                             "with the tracker's point once still, a contact by probing, a template hole seated by "
                             "hand; Ctrl-C stops the arm and keeps what is recorded, running it again resumes",
                        epilog=INTERRUPT_HELP)
    co.add_argument("plan", help="the plan CSV: x_mm,y_mm,z_mm (targets), with surface (contacts), or "
                                 "surface,grid_x_mm,grid_y_mm,template (holes)")
    co.add_argument("--out", required=True, help="folder for poses.csv and the recordings (MCAP)")
    _add_visit_options(co, speed_help)
    co.set_defaults(run=cmd_collect, corrected=False)
    add_check_parser(sub, moving, speed_help)
    g = sub.add_parser("graph", parents=[quick], help="the nodes, topics and services on the graph (in --ns)")
    g.add_argument("--wait", type=_positive("--wait"), default=10.0, help="seconds to wait for discovery at most "
                                                                           "(default 10)")
    g.set_defaults(run=cmd_graph)
    return p


def _add_visit_options(parser: argparse.ArgumentParser, speed_help: str) -> None:
    """How collect and check visit a plan's poses and take each one."""
    parser.add_argument("--speed", type=_speed, help=speed_help)
    parser.add_argument("--tracker-topic", default="tracker/point",
                        help="the measuring device's geometry_msgs/PointStamped topic, metres (in --ns unless "
                             "absolute; default tracker/point)")
    parser.add_argument("--window", type=_positive("--window"), default=Settling().window_s,
                        help=f"seconds the arm must be still and the measurement steady before a pose is taken "
                             f"(default {Settling().window_s:g})")
    parser.add_argument("--drift", type=_positive("--drift"), default=Settling().drift_mm,
                        help=f"how much the measurement may still drift across the window beyond its noise, mm "
                             f"(default {Settling().drift_mm:g})")
    parser.add_argument("--settle-timeout", type=_positive("--settle-timeout"), default=10.0,
                        help="seconds to wait for a pose to settle (default 10)")
    parser.add_argument("--depth", type=_positive("--depth"), default=40.0,
                        help="a contact's probe looks this far below its start, mm (default 40)")
    parser.add_argument("--marker-topic", default="marker/pose",
                        help="the camera node's marker pose (geometry_msgs/PoseWithCovarianceStamped, "
                             "swiftpro_camera), for a plan's views (in --ns unless absolute; default marker/pose)")
    parser.add_argument("--wrist-settle", type=_positive("--wrist-settle"), default=0.6,
                        help="seconds the wrist servo is given to turn before a view is taken (default 0.6)")
    parser.add_argument("--seat-service", metavar="SERVICE",
                        help="seat the tip in each hole through this swiftpro_msgs/SeatTip service (the simulator's "
                             "hand, e.g. /swiftpro_scene/seat) instead of asking you to, by hand, and Enter")


def add_check_parser(sub: Any, moving: argparse.ArgumentParser, speed_help: str) -> None:
    ch = sub.add_parser("check", parents=[moving],
                        help="check the calibration on the arm: visit targets with the calibrated driver and print "
                             "what the measuring device says there against each (tracker points; a contact's "
                             "height above its surface; a seated hole's point), with the RMS",
                        epilog=INTERRUPT_HELP)
    ch.add_argument("plan", nargs="?", help="a plan CSV (swiftpro_calibrate plan), or --target")
    ch.add_argument("--target", type=float, nargs=3, action="append", metavar=("X", "Y", "Z"),
                    help="a tracked target, mm (firmware frame); again for more")
    ch.add_argument("--out", help="folder for what was measured (poses.csv, the recording); default a new "
                                  "temporary one")
    ch.add_argument("--calibration", help="the calibration to check (its tracker frame, fitted surfaces and "
                                          "templates); default the driver's calibration_file")
    ch.add_argument("--surfaces", help="the surfaces file (contacts and holes: their planes and templates)")
    ch.add_argument("--max-error", type=_positive("--max-error"), metavar="MM",
                    help="exit 2 when the RMS of any kind is above this, mm (default: report only)")
    _add_visit_options(ch, speed_help)
    ch.set_defaults(run=cmd_check, corrected=True)


def _stop_the_arm(session: Session, args: argparse.Namespace) -> None:
    """After Ctrl-C in a command that moves the arm: the quick stop, and a line saying how it went."""
    from std_srvs.srv import Trigger

    session.quiet = True
    try:
        response = session.call(Trigger, _name(args.ns, f"{DRIVER}/stop"), Trigger.Request(), STOP_TIMEOUT_S)
        said = "the arm was stopped" if response.success else f"the stop failed: {response.message}"
    except (CommandFailed, KeyboardInterrupt) as error:
        said = f"the arm may still be moving: {error or 'interrupted again'}; run swiftpro stop"
    print(f"swiftpro {args.command}: interrupted: {said}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    ours, ros_args = split_ros_args(argv)
    args = build_parser().parse_args(ours)
    signal.signal(signal.SIGTERM, stop_like_ctrl_c)
    signal.signal(signal.SIGINT, stop_like_ctrl_c)
    # Signals are raised only where the command waits (Session.spin_once), never inside rclpy.
    with signals_held():
        return _run(args, ros_args)


def _run(args: argparse.Namespace, ros_args: list[str]) -> int:
    session = None
    code = 1  # an unexpected error's (its traceback follows)
    try:
        session = Session(ros_args, args.command)
        args.run(session, args)
        interruption_point()  # a signal during a command that did not wait is still its end
        code = 0
    except CommandFailed as error:
        print(f"swiftpro {args.command}: {error}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        if session is not None and args.command in MOVING:
            _stop_the_arm(session, args)
        code = 130
    finally:
        if session is not None:
            session.close(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
