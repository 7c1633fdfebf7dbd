"""A separate process serving swiftpro_msgs/srv/MoveTo that echoes the target (DDS round-trip test)."""
import sys

import rclpy

from swiftpro_msgs.srv import MoveTo


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("moveto_echo_server")

    def on_request(request: MoveTo.Request, response: MoveTo.Response) -> MoveTo.Response:
        response.success = True
        response.message = f"echo from pid {__import__('os').getpid()}"
        response.x, response.y, response.z = request.x, request.y, request.z
        return response

    node.create_service(MoveTo, "moveto_echo", on_request)
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
