"""`make demo`: a whole commissioning-and-calibration session on the simulated arm.

1. a simulated arm whose true geometry is off by realistic manufacturing deviations, and a laser
   tracker; 2. the driver on its port; 3. the positioning error before calibration at test targets;
4. planned calibration poses, driven and recorded (MCAP and CSV); 5. the ~/calibrate service;
6. the driver reloads the calibration and the same targets are measured again; 7. everything in
one folder with a short report. Exits 0 only if the error really dropped.
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from swiftpro_ros.processes import ChildProcesses
from swiftpro_ros.sim.port import DEFAULT_FIRMWARE
from swiftpro_ros.sim.tracker import DEFAULT_NOISE_MM

STEP = "\n=== "
WARM_UP_MOVES = 10  # calibrated moves before the test targets: the driver learns its stepping (driver/stepping.py)
REQUIRED_DROP = 3.0  # the demo succeeds when calibration cuts the RMS error at the test targets this much
# A measurement is taken when this many of the tracker's points in a row lie this close to their
# mean: the tool at rest, however late the points come (a loaded machine delivers them in bursts).
STILL_POINTS = 15
STILL_MM = 5.0 * DEFAULT_NOISE_MM


def rms(errors: np.ndarray) -> float:
    return float(np.sqrt(np.mean(errors ** 2)))


def error_dropped(before: np.ndarray, after: np.ndarray) -> bool:
    return rms(after) < rms(before) / REQUIRED_DROP


def fresh_folder(path: Path) -> Path:
    """The demo's output folder, emptied (absolute)."""
    out = path.resolve()
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    return out


def executable(name: str) -> str:
    found = Path(sys.executable).with_name(name)
    if not found.exists():
        raise SystemExit(f"demo: {name} is not installed next to {sys.executable}; run `make demo`")
    return str(found)


def keep_output(process: subprocess.Popen, path: Path) -> threading.Thread:
    """The rest of a child's output into ``path`` (a pipe nobody reads fills, and its writer stops)."""
    def copy() -> None:
        with path.open("a") as log:
            for line in process.stdout:
                log.write(line)
                log.flush()
    thread = threading.Thread(target=copy, daemon=True)
    thread.start()
    return thread


def warnings_in(path: Path, count: int = 20) -> list[str]:
    """The last warnings and errors a node logged into ``path`` (its ROS log's and its Python
    logging's, which prints warnings bare)."""
    if not path.exists():
        return []
    lines = path.read_text(errors="replace").splitlines()
    return [line for line in lines if line.strip() and not line.startswith(("[INFO]", "[DEBUG]"))][-count:]


def wait_line(process: subprocess.Popen, text: str, timeout_s: float, what: str) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if text in line:
            return line.strip()
        if not line and process.poll() is not None:
            break
    raise SystemExit(f"demo: {what} did not start (exit code {process.poll()})")


class Session:
    """The demo's own ROS node: service clients, the tracker and state subscriptions."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger

        from swiftpro_msgs.msg import SwiftproState
        from swiftpro_msgs.srv import Calibrate, MoveTo

        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("swiftpro_demo")
        self.points: list[tuple[float, np.ndarray]] = []
        self.state = None
        self.joints = None
        self.node.create_subscription(PointStamped, "tracker/point", self._on_point, 100)
        self.node.create_subscription(SwiftproState, "SwiftproState_topic", lambda m: setattr(self, "state", m), 10)
        self.node.create_subscription(JointState, "joint_states", lambda m: setattr(self, "joints", m), 10)
        self.move = self.node.create_client(MoveTo, "swiftpro_driver/move_to")
        self.finish = self.node.create_client(Trigger, "swiftpro_recorder/finish")
        self.calibrate = self.node.create_client(Calibrate, "swiftpro_calibration_node/calibrate")
        self.types = {"MoveTo": MoveTo, "Trigger": Trigger, "Calibrate": Calibrate}
        self.settled: set[int] = set()  # clients whose server has had time to match their reply reader

    def _on_point(self, msg) -> None:
        self.points.append((time.monotonic(), np.array([msg.point.x, msg.point.y, msg.point.z]) * 1000.0))
        del self.points[:-1000]

    def spin_until(self, condition, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise SystemExit(f"demo: timed out after {timeout_s} s waiting for {what}")
            self.rclpy.spin_once(self.node, timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() > end, seconds + 1.0, f"{seconds} s to pass")

    def call(self, client, request, timeout_s: float, what: str):
        self.spin_until(client.service_is_ready, 30.0, f"the {what} service")
        if id(client) not in self.settled:
            # Ready means we see the server; right after that, Fast DDS's server may not yet see
            # our reply reader and would drop the first reply ("failed to send response").
            self.spin_for(0.5)
            self.settled.add(id(client))
        future = client.call_async(request)
        self.spin_until(future.done, timeout_s, f"the {what} reply")
        return future.result()

    def move_to(self, point: np.ndarray) -> None:
        MoveTo = self.types["MoveTo"]
        response = self.call(self.move, MoveTo.Request(x=float(point[0]), y=float(point[1]), z=float(point[2])),
                             60.0, "move_to")
        if not response.success:
            raise SystemExit(f"demo: move_to {np.round(point, 2).tolist()} failed: {response.message}")

    def measure(self, settle_s: float = 0.15, count: int = STILL_POINTS, timeout_s: float = 10.0) -> np.ndarray:
        """Mean of the first ``count`` tracker points in a row, arrived ``settle_s`` after the move's
        reply, that lie within ``STILL_MM`` of their mean: the tool at rest."""
        # Discovery can take a moment after the start (under load, longer than the window).
        self.spin_until(lambda: len(self.points) > 0, 15.0, "the tracker's first point (is it publishing?)")
        start = time.monotonic() + settle_s
        found: list[np.ndarray] = []

        def still() -> bool:
            # A count, not a time window: on a loaded machine the points came in bursts, and a
            # window of 0.3 s once caught fewer than three. And points still, not merely late ones:
            # a burst can hold points measured before the tool came to rest.
            points = np.array([p for t, p in self.points if t >= start])
            for first in range(len(points) - count + 1):
                window = points[first:first + count]
                if np.linalg.norm(window - window.mean(axis=0), axis=1).max() <= STILL_MM:
                    found.append(window.mean(axis=0))
                    return True
            return False
        self.spin_until(still, settle_s + timeout_s,
                        f"{count} tracker points in a row of the arm at rest, within {STILL_MM:g} mm (is the tracker "
                        "publishing, is the arm still?)")
        return found[0]

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def test_errors(session: Session, targets: np.ndarray, label: str) -> np.ndarray:
    errors = []
    for i, target in enumerate(targets):
        session.move_to(target)
        errors.append(float(np.linalg.norm(session.measure() - target)))
        print(f"  target {i + 1}/{len(targets)} {np.round(target, 1).tolist()} mm: tool off by {errors[-1]:.3f} mm",
              flush=True)
    errors = np.array(errors)
    print(f"  {label}: RMS {rms(errors):.3f} mm, max {errors.max():.3f} mm")
    return errors


def write_report(out: Path, seed: int, before: np.ndarray, after: np.ndarray, calibration_message: str,
                 poses: int) -> Path:
    from swiftpro_ros.files import write_atomic

    rms_b, rms_a = rms(before), rms(after)
    verdict = (f"The tool error at the test targets dropped {rms_b / rms_a:.1f}x." if error_dropped(before, after) else
               f"The tool error at the test targets did NOT drop {REQUIRED_DROP:g}x: {rms_b:.3f} mm before, "
               f"{rms_a:.3f} mm after.")
    rows = "\n".join(f"| {i + 1} | {b:.3f} | {a:.3f} |" for i, (b, a) in enumerate(zip(before, after)))
    text = f"""# swiftpro_ros demo report

A simulated Swift Pro with a perturbed true geometry (seed {seed}), measured by a simulated laser
tracker (0.02 mm noise), calibrated from {poses} planned poses.

| | RMS error (mm) | max error (mm) |
|---|---|---|
| before calibration (firmware model) | {rms_b:.3f} | {before.max():.3f} |
| after calibration (driver uses the calibrated model) | {rms_a:.3f} | {after.max():.3f} |

{verdict}

![error before and after](error_before_after.png)

| test target | before (mm) | after (mm) |
|---|---|---|
{rows}

## Files
- [calibration.yaml](calibration.yaml): the calibrated geometry the driver loaded
- [true_geometry.yaml](true_geometry.yaml): the simulator's truth, for comparison
- [recording/poses.csv](recording/poses.csv) and [recording/recording/](recording/recording): \
the recorded poses (CSV) and the raw rosbag2 (MCAP)
- [error_before_after.png](error_before_after.png): the tool error at each test target, before and after
- [plots/residuals.png](plots/residuals.png), [plots/parameters.png](plots/parameters.png): \
the fit (residuals per pose; each parameter's deviation from nominal per iteration, per unit)
- [plots/accuracy.png](plots/accuracy.png): the predicted accuracy over the workspace, in the arm's \
angles and its plane, with the sampled region and the held-out error on its scale
- [driver.log](driver.log), [sim.log](sim.log): what the driver and the simulated arm said

## Calibration report
```
{calibration_message}
```
"""
    return write_atomic(out / "report.md", text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="swiftpro_demo", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7, help="seed of the simulated arm's deviations")
    parser.add_argument("--poses", type=int, default=80, help="calibration poses to plan and record")
    parser.add_argument("--targets", type=int, default=8, help="test targets measured before and after")
    parser.add_argument("--time-scale", type=float, help="simulated time runs this much faster (default 5; 1 with "
                                                          "--emulate)")
    parser.add_argument("--emulate", action="store_true",
                        help="the maker's firmware image itself moves the simulated arm, on an emulated board "
                             "(swiftpro_sim --emulate: simavr and the images, docs/board.md), in real time")
    parser.add_argument("--firmware", default=DEFAULT_FIRMWARE, metavar="VERSION",
                        help=f"firmware the simulated arm runs: 3.2.0 or 4.10.0 (default {DEFAULT_FIRMWARE})")
    parser.add_argument("--unmodelled", default="all", metavar="KINDS",
                        help="the simulated arm's errors outside any rigid model: all (default), none, or a "
                             "comma-separated list of encoder, backlash, compliance, tilt")
    parser.add_argument("--output", type=Path, default=Path("demo-output"), help="folder for everything (replaced)")
    args = parser.parse_args(argv)
    if args.time_scale is None:
        args.time_scale = 1.0 if args.emulate else 5.0

    from swiftpro_calibration.planning import candidate_poses, plan_poses
    from swiftpro_calibration.plots import error_comparison_plot
    from swiftpro_ros.kinematics import firmware

    out = fresh_folder(args.output)
    link = out / "ttySwiftPro"
    started = time.monotonic()
    with ChildProcesses() as children:
        moved_by = (f", moved by the maker's firmware {args.firmware} itself on an emulated board"
                    if args.emulate else "")
        print(f"{STEP}1. simulated arm (true geometry perturbed, seed {args.seed}; "
              f"unmodelled errors: {args.unmodelled}; its time runs {args.time_scale:g}x faster, "
              f"--time-scale{moved_by}) and laser tracker", flush=True)
        sim = children.start([executable("swiftpro_sim"), "--perturb", str(args.seed), "--unmodelled", args.unmodelled,
                              "--link", str(link), "--tracker", "--time-scale", str(args.time_scale),
                              "--write-truth", str(out / "true_geometry.yaml"), "--seed", str(args.seed),
                              "--firmware", args.firmware, *(["--emulate"] if args.emulate else [])],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        print("  " + wait_line(sim, "serving", 30, "swiftpro_sim"))
        keep_output(sim, out / "sim.log")
        print(f"{STEP}2. driver on {link} (its log: driver.log)", flush=True)
        driver_log = out / "driver.log"
        with driver_log.open("w") as log:  # the child holds its own copy of the file
            children.start([executable("swiftpro_bringup"), "--ros-args", "-p", f"port:={link}",
                            "-p", "report_rate:=50.0"], stdout=log, stderr=subprocess.STDOUT)
        children.start([executable("swiftpro_calibration_node"), "--ros-args",
                        "-p", f"output:={out / 'calibration.yaml'}",
                        "-p", f"dataset:={out / 'recording' / 'poses.csv'}", "-p", f"plots_dir:={out / 'plots'}"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        session = Session()
        try:
            session.spin_until(lambda: session.state is not None and session.joints is not None, 30.0,
                               "SwiftproState_topic and /joint_states")
            s = session.state
            print(f"  SwiftproState_topic: angles B={s.motor_angle1:.2f} L={s.motor_angle2:.2f} "
                  f"R={s.motor_angle3:.2f} deg, tool ({s.x:.2f}, {s.y:.2f}, {s.z:.2f}) mm")
            print("  /joint_states: "
                  + ", ".join(f"{n}={p:.3f}" for n, p in zip(session.joints.name, session.joints.position)))

            targets = np.array(firmware.fk(*candidate_poses(args.targets, seed=1000 + args.seed).T)).T
            print(f"{STEP}3. positioning error before calibration ({len(targets)} test targets, tracker vs target)",
                  flush=True)
            before = test_errors(session, targets, "before calibration")

            plan = candidate_poses(1500, seed=args.seed)
            chosen = plan[plan_poses(args.poses, plan)]
            print(f"{STEP}4. {len(chosen)} planned calibration poses (D-optimal from {len(plan)} candidates), recorded",
                  flush=True)
            children.start([executable("swiftpro_recorder"), "--ros-args", "-p", f"output_dir:={out / 'recording'}"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            session.spin_until(lambda: session.finish.service_is_ready(), 30.0, "the recorder")
            for i, angles in enumerate(chosen):
                session.move_to(np.array(firmware.fk(*angles)).ravel())
                session.spin_for(0.7)  # a still pose for the recorder
                if (i + 1) % 10 == 0 or i + 1 == len(chosen):
                    print(f"  pose {i + 1}/{len(chosen)} recorded", flush=True)
            finished = session.call(session.finish, session.types["Trigger"].Request(), 30.0, "recorder finish")
            if not finished.success:
                raise SystemExit(f"demo: the recording failed: {finished.message}")
            print("  " + finished.message)

            print(f"{STEP}5. ~/calibrate", flush=True)
            Calibrate = session.types["Calibrate"]
            result = session.call(session.calibrate, Calibrate.Request(), 300.0, "calibrate")
            if not result.success:
                raise SystemExit(f"demo: calibration failed: {result.message}")
            print("\n".join("  " + line for line in result.message.splitlines()))

            # The firmware steps open loop from where it last read its encoders; with the
            # calibration the driver learns, move by move, what its commands read as on this arm.
            warm_up = chosen[:: max(1, len(chosen) // WARM_UP_MOVES)][:WARM_UP_MOVES]
            print(f"{STEP}6. {len(warm_up)} moves for the driver to learn its stepping, then the same targets "
                  "with the calibrated driver", flush=True)
            for angles in warm_up:
                session.move_to(np.array(firmware.fk(*angles)).ravel())
            after = test_errors(session, targets, "after calibration")
        finally:
            session.close()
    error_comparison_plot(before, after, out / "error_before_after.png")
    report = write_report(out, args.seed, before, after, result.message, len(chosen))
    rms_b, rms_a = rms(before), rms(after)
    print(f"{STEP}7. results in {out}: report {report.name}, plots, calibration.yaml, recording")
    print(f"\ntool error at the test targets: RMS {rms_b:.3f} mm -> {rms_a:.3f} mm ({rms_b / rms_a:.1f}x lower); "
          f"{time.monotonic() - started:.0f} s in all")
    if not error_dropped(before, after):
        said = warnings_in(out / "driver.log")
        print("\n".join(["demo: the calibrated error did not drop enough"]
                        + (["the driver's last warnings (driver.log):"] + said if said else [])), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
