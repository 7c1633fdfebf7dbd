"""Test-wide set-up: every test run gets its own DDS domain, discovery stays on this machine."""
import os
import sys
from pathlib import Path

# Set before any rclpy import (in this process and in every child it starts), so parallel runs and
# other ROS traffic on the machine never meet these tests.
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("PYTHONUNBUFFERED", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
