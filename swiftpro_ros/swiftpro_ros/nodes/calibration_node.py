"""`swiftpro_calibration_node`: the ~/calibrate service; writes the calibration file and tells the
driver to use it."""
from __future__ import annotations

import threading
from pathlib import Path

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node

from swiftpro_calibration.errors import CalibrationError
from swiftpro_calibration.pipeline import calibrate
from swiftpro_calibration.recording import load_poses
from swiftpro_calibration.setups import Setups
from swiftpro_calibration.solver import FitOptions
from swiftpro_calibration.terms import parse_terms
from swiftpro_msgs.srv import Calibrate
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.kinematics.firmware import Mode
from swiftpro_ros.nodes.edge import answered
from swiftpro_ros.nodes.params import declare
from swiftpro_ros.nodes.runner import run_node


class CalibrationNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("swiftpro_calibration_node", **node_options)
        self.default_dataset = declare(self, "dataset", "recording/poses.csv",
                                       "pose data used when a request names none")
        self.default_output = declare(self, "output", "calibration.yaml",
                                      "calibration file written when a request names none")
        # Relative names: in this node's namespace, the arm's own driver and recorder (several arms).
        self.driver = declare(self, "driver_node", "swiftpro_driver",
                              "driver node whose calibration_file is set (in this node's namespace unless absolute)")
        self.recorder = declare(self, "recorder_node", "swiftpro_recorder",
                                "recorder whose last recording (output_dir/poses.csv) a request without a dataset uses "
                                "(in this node's namespace unless absolute)")
        self.folds = declare(self, "folds", -1, "k of the k-fold held-out validation (0 = none; -1 = 10 below "
                             "1000 poses, else 5; repeated on fresh partitions below 1000 poses)", -1, 20)
        if self.folds == 1:  # (the command line refuses it the same way)
            raise SystemExit("swiftpro_calibration_node: parameter folds: 1 fold validates nothing: give 0 (none), "
                             "-1 (auto) or at least 2")
        self.plots_dir = declare(self, "plots_dir", "", "folder for the fit's PNG figures (empty = none)")
        self.mode = declare(self, "mode", 0, "end-effector mode of the data: 0 normal, 1 laser, 2 3D print, 3 pen",
                            0, 3)
        self.fixed = declare(self, "fixed", "", "parameters held at nominal, comma-separated (empty = none)")
        self.terms = declare(self, "terms", "auto", "non-geometric terms: auto (chosen by held-out error), none, "
                             "or comma-separated names (encoder_left, compliance, tilt, ...)")
        self.surfaces = declare(self, "surfaces", "", "surfaces file for data with contacts and template holes "
                                "(YAML: blocks' heights, the seat; empty = every surface an unknown plane)")
        group = ReentrantCallbackGroup()
        self.set_parameters = self.create_client(SetParameters, f"{self.driver}/set_parameters", callback_group=group)
        self.get_recorder = self.create_client(GetParameters, f"{self.recorder}/get_parameters", callback_group=group)
        self.create_service(Calibrate, "~/calibrate", answered(self.get_logger(), "calibrate", self._calibrate),
                            callback_group=group)

    def _tell_driver(self, path: Path) -> str:
        driver = self.resolve_service_name(self.driver)  # in this node's namespace unless absolute
        if not self.set_parameters.wait_for_service(timeout_sec=5.0):
            return f"the driver {driver} is not running: load {path} yourself (calibration_file)"
        request = SetParameters.Request(parameters=[Parameter(name="calibration_file", value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=str(path)))])
        # Twice if need be (setting a parameter again is harmless): right after discovery Fast DDS
        # can drop a reply ("failed to send response"), and the first call is right after it.
        for _attempt in range(2):
            done = threading.Event()
            future = self.set_parameters.call_async(request)
            future.add_done_callback(lambda _f, done=done: done.set())
            if done.wait(5.0):
                break
            self.set_parameters.remove_pending_request(future)
        else:
            return f"the driver {driver} did not answer; load {path} yourself"
        result = future.result().results[0]
        return "the driver now uses it" if result.successful else f"the driver refused it: {result.reason}"

    def _last_recording(self) -> str:
        """The recorder's poses.csv when it runs (its output_dir is absolute); else the ``dataset``
        parameter."""
        if not self.get_recorder.wait_for_service(timeout_sec=2.0):
            return self.default_dataset
        done = threading.Event()
        future = self.get_recorder.call_async(GetParameters.Request(names=["output_dir"]))
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(5.0) or not future.result().values or not future.result().values[0].string_value:
            self.get_recorder.remove_pending_request(future)
            return self.default_dataset
        return str(Path(future.result().values[0].string_value) / "poses.csv")

    def _calibrate(self, request: Calibrate.Request, response: Calibrate.Response) -> Calibrate.Response:
        dataset = request.dataset or self._last_recording()
        output = Path(request.output or self.default_output).resolve()
        fixed = tuple(name.strip() for name in self.fixed.split(",") if name.strip())
        try:
            options = FitOptions(identify_tracker=request.identify_tracker_frame, robust=request.robust, fixed=fixed,
                                 setups=Setups.load(self.surfaces) if self.surfaces else None)
            data = load_poses(dataset)
            done = calibrate(data, options, output, Mode(self.mode), None if self.folds < 0 else self.folds,
                             self.plots_dir or None, dataset, progress=lambda line: self.get_logger().info(line),
                             terms=parse_terms(self.terms))
            result, validation, path = done.result, done.validation, done.path
        except (CalibrationError, SwiftproError) as error:
            response.success, response.message = False, str(error)
            self.get_logger().error(response.message)
            return response
        told = self._tell_driver(path)
        response.success = True
        response.message = "\n".join(done.report() + [f"wrote {path}; {told}"])
        response.parameter_names = list(result.free)
        response.values = [result.values[n] for n in result.free]
        response.standard_deviations = [result.std[n] for n in result.free]
        response.rms_before_mm = validation.rms_before_mm if validation else result.rms_before_mm
        response.rms_after_mm = validation.rms_after_mm if validation else result.rms_after_mm
        response.calibrability = result.final.calibrability_scaled
        return response


def main() -> int:
    # Threads: a long fit must not keep the driver's parameter reply from being processed.
    return run_node(CalibrationNode, lambda: MultiThreadedExecutor(num_threads=3))
