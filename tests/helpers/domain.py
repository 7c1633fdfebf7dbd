"""Which DDS domain a test run uses."""
from collections.abc import Mapping


def dds_domain(environ: Mapping[str, str], pid: int) -> str:
    """The exported ROS_DOMAIN_ID if there is one (a user keeping the tests off a domain in use);
    else one of 1..100 by the process id, so parallel runs do not meet."""
    exported = environ.get("ROS_DOMAIN_ID", "").strip()
    return exported if exported else str(1 + pid % 100)
