"""`swiftpro_sim`: a simulated Swift Pro (firmware 3.2.0 or 4.10.0) on a pseudo-terminal, optionally
with a simulated laser tracker publishing over ROS 2."""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from swiftpro_ros.arguments import split_ros_args
from swiftpro_ros.errors import GeometryFileError, SimulatorError
from swiftpro_ros.kinematics.geometry import Geometry
from swiftpro_ros.processes import ending_within, signals_held, stop_like_ctrl_c
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import DEFAULT_FIRMWARE, Faults, SimulatedPort, firmware_for
from swiftpro_ros.sim.scene import Scene
from swiftpro_ros.sim.tracker import DEFAULT_NOISE_MM, LaserTracker, TrackerPose
from swiftpro_ros.sim.truth import perturbed_geometry
from swiftpro_ros.sim.unmodelled import KINDS, NONE, UnmodelledErrors, drawn


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swiftpro_sim", description=__doc__)
    truth = p.add_mutually_exclusive_group()
    truth.add_argument("--geometry", type=Path, help="true geometry YAML of this arm (default: nominal)")
    truth.add_argument("--perturb", type=int, metavar="SEED",
                       help="draw realistic manufacturing deviations from this seed")
    p.add_argument("--unmodelled", metavar="KINDS",
                   help="the errors no rigid model holds, drawn from the --perturb seed (or 0): a comma-separated "
                        f"list of {', '.join(KINDS)}, or all, or none; default all with --perturb, none without")
    p.add_argument("--write-truth", type=Path, metavar="FILE", help="write the true geometry to FILE (YAML)")
    p.add_argument("--link", type=Path, metavar="PATH", help="also make a symlink to the device, e.g. /tmp/ttySwiftPro")
    p.add_argument("--line-timing", action="store_true", help="every byte takes its 115200-baud time")
    p.add_argument("--time-scale", type=float, default=1.0, help="simulated time runs this many times faster")
    p.add_argument("--firmware", default=DEFAULT_FIRMWARE, metavar="VERSION",
                   help=f"firmware generation to speak: 3.2.0 (Marlin based, what most arms in the field run) "
                        f"or 4.10.0 (Grbl based); default {DEFAULT_FIRMWARE}")
    p.add_argument("--emulate", action="store_true",
                   help="run the maker's firmware image itself (--firmware's) on an emulated board (simavr) that "
                        "moves the simulated body, instead of the simulator's own reading of the firmware; the "
                        "images are read from SWIFTPRO_FIRMWARE_DIR (default ../shared/firmware)")
    p.add_argument("--image", type=Path, metavar="FILE", help="with --emulate: this image (.hex or .elf) instead")
    p.add_argument("--no-power", action="store_true", help="the arm's power supply is unplugged (E24)")
    p.add_argument("--tracker", action="store_true", help="host the simulated laser tracker node (ROS 2)")
    p.add_argument("--tracker-rate", type=float, default=50.0, help="tracker measurements per second")
    p.add_argument("--tracker-noise", type=float, default=DEFAULT_NOISE_MM, help="tracker noise, mm per axis (1 sigma)")
    p.add_argument("--tracker-pose", type=float, nargs=6, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                   help="tracker frame in the robot frame: mm and radians (default identity)")
    p.add_argument("--camera", action="store_true",
                   help="host a simulated webcam (ROS 2: image, camera_info) at another stand per --seed, the marker "
                        "on a holder on the suction cup")
    p.add_argument("--camera-rate", type=float, default=5.0, help="the webcam's pictures per second")
    p.add_argument("--scene", action="store_true",
                   help="a table (not quite level) with a 25 mm gauge block and a template with 8 mm holes on each "
                        "(sim/scene.py): the tip switch closes where the tool meets them; hosts the swiftpro_scene "
                        "node whose ~/seat service seats the detached arm's tip in a hole (ROS 2)")
    faults = p.add_argument_group("fault injection")
    faults.add_argument("--garble", type=float, default=0.0, help="probability that an outgoing line is garbled")
    faults.add_argument("--drop", type=float, default=0.0, help="probability that an outgoing line is lost")
    faults.add_argument("--reply-delay", type=float, default=0.0, help="extra seconds before every reply")
    faults.add_argument("--disconnect-after", type=int, help="unplug the port after this many commands")
    faults.add_argument("--disconnect-every", type=int, metavar="N", help="unplug the port after every N commands")
    faults.add_argument("--reconnect-after", type=float, default=1.0, help="seconds until the port returns")
    faults.add_argument("--seed", type=int, default=0, help="seed of the fault and tracker noise generators")
    return p


def main(argv: list[str] | None = None) -> int:
    ours, ros_args = split_ros_args(argv)
    args = build_parser().parse_args(ours)
    try:
        if args.geometry:
            geometry = Geometry.load(args.geometry)
        elif args.perturb is not None:
            geometry = perturbed_geometry(args.perturb)
        else:
            geometry = Geometry.nominal()
        if args.time_scale <= 0:
            raise ValueError("--time-scale must be positive")
        firmware_for(args.firmware)
        errors = unmodelled_errors(args.unmodelled, args.perturb)
        for name in ("garble", "drop"):
            if not 0.0 <= getattr(args, name) <= 1.0:
                raise ValueError(f"--{name} is a probability between 0 and 1")
        if args.image and not args.emulate:
            raise ValueError("--image is the emulated board's: add --emulate")
        if args.emulate:
            simulated_only = [f"--{name.replace('_', '-')}" for name in ("line_timing", "reply_delay",
                                                                          "disconnect_after", "disconnect_every")
                              if getattr(args, name)]
            if simulated_only:
                raise ValueError(f"{', '.join(simulated_only)}: the simulator's own, not the emulated board's (its "
                                 "UART keeps its own 115200-baud time; of the faults it takes --garble and --drop)")
            from swiftpro_ros.sim import board

            lacking = board.missing(()) or ("" if args.image else board.missing((args.firmware,)))
            if lacking:
                raise ValueError(f"--emulate: {lacking}")
    except (GeometryFileError, ValueError) as error:
        print(f"swiftpro_sim: {error}", file=sys.stderr)
        return 2
    if args.write_truth:
        geometry.save(args.write_truth, comment="True geometry of a simulated Swift Pro (swiftpro_sim).")
    scene = Scene() if args.scene else None
    arm = SimulatedArm(geometry, time_scale=args.time_scale, errors=errors, scene=scene, seed=args.seed)
    arm.power = not args.no_power
    faults = Faults(args.garble, args.drop, args.reply_delay, args.disconnect_after, args.reconnect_after, args.seed,
                    args.disconnect_every)
    if args.emulate:
        from swiftpro_ros.sim.emulated import EmulatedPort

        link = EmulatedPort(arm, args.link, firmware=args.firmware, time_scale=args.time_scale, image=args.image,
                            faults=Faults(args.garble, args.drop, seed=args.seed))
    else:
        link = SimulatedPort(arm, args.link, line_timing=args.line_timing, faults=faults, firmware=args.firmware)
    signal.signal(signal.SIGTERM, stop_like_ctrl_c)
    try:
        device = link.start()
    except SimulatorError as error:
        print(f"swiftpro_sim: {error}", file=sys.stderr)
        return 2
    try:
        where = f"{device} (link {args.link})" if args.link else device
        what = f"the maker's firmware {link.image.name} on an emulated board" if args.emulate else \
            f"a simulated Swift Pro (firmware {args.firmware})"
        print(f"swiftpro_sim: serving {what} on {where}", flush=True)
        if args.perturb is not None:
            print(f"swiftpro_sim: true geometry drawn from seed {args.perturb}", flush=True)
        if errors.any:
            print(f"swiftpro_sim: unmodelled errors ({args.unmodelled or 'all'}): {errors.describe()}", flush=True)
        if scene is not None:
            print(f"swiftpro_sim: scene: table at z {scene.table.height_mm:g} mm (slopes {scene.table.slope_x_deg:g}/"
                  f"{scene.table.slope_y_deg:g} deg), blocks " + ", ".join(f"{n} {b.height_mm:g} mm" for n, b in
                                                                          scene.blocks.items())
                  + f", template pitch {scene.pitch_mm:g} mm placed {', '.join(scene.placements)}", flush=True)
        if args.tracker or scene is not None or args.camera:
            return _run_ros(arm, args, ros_args, scene)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        link.stop()
        print(f"swiftpro_sim: stopped; {link.summary()}", flush=True)
    return 0


def unmodelled_errors(kinds: str | None, seed: int | None) -> UnmodelledErrors:
    """The arm's unmodelled errors from ``--unmodelled`` (``ValueError`` for a kind that is none)."""
    text = ("all" if seed is not None else "none") if kinds is None else kinds.strip()
    if text == "none":
        return NONE
    chosen = KINDS if text == "all" else tuple(k.strip() for k in text.split(",") if k.strip())
    unknown = sorted(set(chosen) - set(KINDS))
    if unknown:
        raise ValueError(f"--unmodelled: unknown error(s) {', '.join(unknown)} (known: {', '.join(KINDS)}, all, none)")
    return drawn(seed or 0).without(*(k for k in KINDS if k not in chosen))


def _run_ros(arm: SimulatedArm, args: argparse.Namespace, ros_args: list[str], scene: Scene | None) -> int:
    """The simulator's ROS side: the laser tracker (``--tracker``), the scene's hand (``--scene``) and the
    webcam (``--camera``)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from swiftpro_ros.nodes.runner import hand_signals_to_rclpy, init_holding_signals

    init_holding_signals([sys.argv[0], *ros_args])
    from swiftpro_ros.nodes import edge

    nodes: list = []
    executor = None
    try:
        with signals_held(raise_at_end=True):  # a signal while the nodes are made: their end once made
            nodes = _make_ros_nodes(arm, args, scene)
            executor = SingleThreadedExecutor()
            for node in nodes:
                executor.add_node(node)
        hand_signals_to_rclpy()
        # rclpy's own SIGINT/SIGTERM handlers shut the context down; a callback's failure is logged
        # and spinning goes on (a timer caught by the shutdown must not end the process with a traceback).
        edge.spin(executor, nodes[0].get_logger())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        with ending_within("swiftpro_sim"):
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0


def _make_ros_nodes(arm: SimulatedArm, args: argparse.Namespace, scene: Scene | None) -> list:
    nodes = []
    if args.tracker:
        from swiftpro_ros.nodes.tracker_node import TOPIC, TrackerNode

        pose = TrackerPose.from_xyz_rpy(tuple(args.tracker_pose[:3]), tuple(args.tracker_pose[3:])) \
            if args.tracker_pose else TrackerPose()
        nodes.append(TrackerNode(LaserTracker(arm, pose, args.tracker_noise, seed=args.seed), args.tracker_rate))
        print(f"swiftpro_sim: laser tracker publishing {TOPIC} at {args.tracker_rate} Hz, "
              f"noise {args.tracker_noise} mm", flush=True)
    if args.camera:
        from swiftpro_ros.nodes.sim_camera_node import IMAGE_TOPIC, SimCameraNode
        from swiftpro_ros.sim import camera_scene
        from swiftpro_ros.sim.camera import Imaging, SimulatedCamera

        camera = SimulatedCamera(camera_scene.WEBCAM, camera_scene.camera_pose(args.seed),
                                 imaging=Imaging(seed=args.seed))
        nodes.append(SimCameraNode(arm, camera, camera_scene.WristServo.drawn(args.seed), args.camera_rate))
        print(f"swiftpro_sim: webcam publishing {IMAGE_TOPIC} at {args.camera_rate:g} Hz (1280x720, its stand "
              f"drawn from seed {args.seed})", flush=True)
    if scene is not None:
        from swiftpro_ros.nodes.scene_node import SceneNode

        nodes.append(SceneNode(arm, scene, seed=args.seed))
        print("swiftpro_sim: the scene's hand: swiftpro_scene/seat", flush=True)
    return nodes


if __name__ == "__main__":
    sys.exit(main())
