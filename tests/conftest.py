"""Test-wide set-up: every test run gets its own DDS domain, discovery stays on this machine."""
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers.domain import dds_domain  # noqa: E402 - the path above first

# Set before any rclpy import (in this process and in every child it starts), so parallel runs and
# other ROS traffic on the machine never meet these tests; a domain the user exported is kept.
os.environ["ROS_DOMAIN_ID"] = dds_domain(os.environ, os.getpid())
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("PYTHONUNBUFFERED", "1")
