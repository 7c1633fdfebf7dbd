"""A camera beside the arm: its pinhole model, the printed marker the tool carries, and finding
that marker in an image (pure: OpenCV and numpy, no ROS)."""
