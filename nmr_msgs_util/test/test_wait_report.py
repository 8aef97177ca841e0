"""The one rule by which blocked nodes say what they wait for."""
from nmr_msgs_util.wait_report import WaitReport


def test_first_line_after_a_second_then_every_five():
    lines = []
    report = WaitReport(lines.append)
    assert [report.report('odom', 0.0, t) for t in (0.5, 1.0, 1.1, 3.0, 6.0, 6.2)] == \
        [False, False, True, False, False, True]
    assert lines == ['waiting for odom', 'waiting for odom']


def test_a_new_wait_is_reported_again_after_a_second():
    lines = []
    report = WaitReport(lines.append)
    assert report.report('cmd_vel stamped 0.010 s', 0.0, 1.5)
    assert not report.report('cmd_vel stamped 0.020 s', 2.0, 2.9)
    assert report.report('cmd_vel stamped 0.020 s', 2.0, 3.1)  # 1.6 s after the last line, a new wait
    assert lines[-1] == 'waiting for cmd_vel stamped 0.020 s'
