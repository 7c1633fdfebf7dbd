"""The test run's DDS domain: the user's exported one is kept (a shared machine's domain in use)."""
from helpers.domain import dds_domain


def test_an_exported_ros_domain_id_is_kept():
    assert dds_domain({"ROS_DOMAIN_ID": "42"}, pid=1234) == "42"


def test_without_one_each_run_takes_its_own_by_process_id():
    assert dds_domain({}, pid=1234) == str(1 + 1234 % 100)
    assert dds_domain({"ROS_DOMAIN_ID": " "}, pid=99) == "100"
    assert dds_domain({}, pid=5) != dds_domain({}, pid=6)
