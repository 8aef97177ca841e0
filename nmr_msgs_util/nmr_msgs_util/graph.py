"""What the ROS graph says about a node's own topics: peers of another message type.

A topic has one type per DDS participant, and a peer of another type never
matches: ``teleop_twist_keyboard`` publishes ``Twist`` on ``cmd_vel`` while the
plant listens for ``TwistStamped``, and nothing is received, without a word.
``TypeMismatchWatch`` finds such peers in the graph and says once which
parameter to set.
"""
from __future__ import annotations

from collections import Counter
from typing import Optional, Set


UNKNOWN = '_NODE_NAME_UNKNOWN_'  # an endpoint seen before its node's name reached the graph


def node_of(endpoint_info) -> str:
    """'/ns/name' of a TopicEndpointInfo ('?' while the graph does not know it yet)."""
    if endpoint_info.node_name == UNKNOWN:
        return '?'
    return f'{endpoint_info.node_namespace.rstrip("/")}/{endpoint_info.node_name}'


def followed_type(counts, configured, other):
    """The message type a subscription should have: ``configured`` while anyone publishes it
    or nobody publishes ``other``, else ``other`` (e.g. teleop's Twist for a TwistStamped plant).
    ``counts``: publishers per type name (``TypeMismatchWatch.check``); the types are classes."""
    if counts[type_name(configured)] or not counts[type_name(other)]:
        return configured
    return other


def type_name(msg_type) -> str:
    """'geometry_msgs/msg/Twist' of a message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


class TypeMismatchWatch:
    """Peers of ``endpoint``'s topic (publishers of a subscription, or the reverse)
    whose type is not ``own_type``.

    ``check()`` counts the peers per type (own type included) and logs one
    warning per new (peer node, foreign type) with ``hint``, e.g. 'set
    stamped_cmd_vel:=false'.
    """

    def __init__(self, node, endpoint, own_type, hint: str):
        self._node, self._endpoint, self._hint = node, endpoint, hint
        self.own_type = type_name(own_type)
        self._told: Set[tuple] = set()
        self._is_subscription = hasattr(endpoint, 'get_publisher_count')

    def _peers(self):
        topic = self._endpoint.topic_name
        if self._is_subscription:
            return self._node.get_publishers_info_by_topic(topic), 'publishes'
        return self._node.get_subscriptions_info_by_topic(topic), 'subscribes'

    def set_endpoint(self, endpoint, own_type) -> None:
        self._endpoint, self.own_type = endpoint, type_name(own_type)
        self._told.clear()

    def check(self) -> Optional[Counter]:
        """None while a peer is not named in the graph yet (it is within about a second)."""
        peers, verb = self._peers()
        if any(node_of(p) == '?' for p in peers):
            return None
        foreign = {(node_of(p), p.topic_type) for p in peers if p.topic_type != self.own_type}
        for peer, kind in sorted(foreign - self._told):
            self._node.get_logger().warn(
                f'{peer} {verb} {self._endpoint.topic_name} as {kind}, this node as {self.own_type}: '
                f'they never match; {self._hint}')
        self._told |= foreign
        return Counter(p.topic_type for p in peers)
