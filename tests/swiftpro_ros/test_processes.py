"""Signals taken as Ctrl-C: raised at once, or, while held, only where the program chooses; and a
process's last teardown that cannot keep it from ending."""
import os
import signal
import time

import pytest

from swiftpro_ros.processes import interruption_point, signals_held, stop_like_ctrl_c


@pytest.fixture
def usr1_as_ctrl_c():
    before = signal.signal(signal.SIGUSR1, stop_like_ctrl_c)
    yield lambda: os.kill(os.getpid(), signal.SIGUSR1)
    signal.signal(signal.SIGUSR1, before)


def test_a_signal_outside_a_held_block_interrupts_at_once(usr1_as_ctrl_c):
    with pytest.raises(KeyboardInterrupt):
        usr1_as_ctrl_c()
        for _ in range(1000):  # the handler runs between two bytecodes of the main thread
            pass


def test_a_held_signal_is_raised_at_the_next_interruption_point_and_only_once(usr1_as_ctrl_c):
    with signals_held():
        usr1_as_ctrl_c()
        sum(range(1000))  # it does not interrupt here
        with pytest.raises(KeyboardInterrupt):
            interruption_point()
        interruption_point()  # taken already


def test_a_signal_held_but_never_raised_does_not_outlive_its_block(usr1_as_ctrl_c):
    with signals_held():
        usr1_as_ctrl_c()
        sum(range(1000))
    interruption_point()  # nothing pending after the block


def test_a_teardown_that_hangs_ends_the_process_with_its_code_and_says_so():
    import subprocess
    import sys

    script = ("import time\nfrom swiftpro_ros.processes import ending_within\n"
              "with ending_within('hung', code=3, seconds=0.5):\n    time.sleep(30)\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=20)
    assert result.returncode == 3
    assert "hung: the ROS 2 shutdown did not end within 0.5 s" in result.stderr


def test_a_teardown_that_hangs_holding_the_interpreter_still_ends_the_process_and_says_so():
    import subprocess
    import sys

    # sum() over a range runs in C and never lets another Python thread run, as rclpy's hung
    # C++ node destruction did: the Timer cannot fire, the C watchdog must
    script = ("from swiftpro_ros.processes import ending_within\n"
              "with ending_within('held', code=0, seconds=0.5):\n    sum(range(10**14))\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert "Timeout (0:00:02.500000)!" in result.stderr  # faulthandler's header, then the stacks
    assert "Traceback" not in result.stderr


def test_a_teardown_that_ends_in_time_leaves_the_process_alone():
    from swiftpro_ros.processes import ending_within

    with ending_within("quick", seconds=0.2):
        pass
    time.sleep(0.4)  # the timer was cancelled: still here
