"""ROS wrapper of the simulated scene's hand (``swiftpro_sim --scene``): ``~/seat`` seats the
detached arm's tip in a template's hole, as a user does by hand."""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from swiftpro_msgs.srv import SeatTip
from swiftpro_ros.errors import SwiftproError
from swiftpro_ros.nodes.edge import answered
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.scene import Scene, seated_joints


class SceneNode(Node):
    def __init__(self, arm: SimulatedArm, scene: Scene, seed: int = 0) -> None:
        super().__init__("swiftpro_scene")
        self.arm, self.scene, self._seed = arm, scene, seed
        self.create_service(SeatTip, "~/seat", answered(self.get_logger(), "seat", self._seat))

    def _seat(self, request: SeatTip.Request, response: SeatTip.Response) -> SeatTip.Response:
        if request.placement not in self.scene.placements:
            response.success = False
            response.message = (f"the scene has no template placement {request.placement!r} "
                                f"(it has {', '.join(self.scene.placements)})")
            return response
        self._seed += 1  # each seating its own scatter
        try:
            joints = seated_joints(self.arm.geometry, self.scene, request.placement,
                                   np.array([[request.grid_x_mm, request.grid_y_mm]]), self.arm.errors, self._seed)[0]
            self.arm.seat_by_hand(joints)
        except (RuntimeError, ValueError, SwiftproError) as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.message = (f"tip seated in hole ({request.grid_x_mm:g}, {request.grid_y_mm:g}) mm of "
                            f"{request.placement}")
        return response
