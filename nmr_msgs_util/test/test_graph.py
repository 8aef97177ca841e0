"""Which cmd_vel type a real-time plant follows (graph counts in, a message class out)."""
from collections import Counter

from geometry_msgs.msg import Twist, TwistStamped

from nmr_msgs_util.graph import followed_type, type_name

STAMPED, PLAIN = type_name(TwistStamped), type_name(Twist)


def test_type_names():
    assert (STAMPED, PLAIN) == ('geometry_msgs/msg/TwistStamped', 'geometry_msgs/msg/Twist')


def test_the_configured_type_unless_only_the_other_is_published():
    assert followed_type(Counter(), TwistStamped, Twist) is TwistStamped  # nobody: as configured
    assert followed_type(Counter({PLAIN: 1}), TwistStamped, Twist) is Twist  # teleop alone
    assert followed_type(Counter({PLAIN: 1, STAMPED: 1}), TwistStamped, Twist) is TwistStamped  # both
    assert followed_type(Counter({STAMPED: 2}), Twist, TwistStamped) is TwistStamped  # a Twist plant
