"""The lockstep floor: the least two rclpy processes can do per step, for ``make bench`` to
hold the full chain against (issue 15).

A plant publishes ``odom`` (nav_msgs/Odometry) and ``/clock`` stamped t and waits; a controller
answers each odometry with a ``cmd_vel`` (geometry_msgs/TwistStamped) of the same stamp; the
plant then steps to t + dt. No physics, no law, no recorder, no parameters: what is left is DDS,
message construction and the executor. ``--executor`` picks the executor both sides spin, so the
floor is measured with the one the suite's nodes use and with rclpy's default.

    python bench/minimal_pair.py --steps 3000 [--executor events|single]
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

DT_NS = 10_000_000
WARM_UP = 100          # steps before the clock starts: discovery and first-sample latency


def _executor(kind: str):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def _plant(steps: int, kind: str) -> None:
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    rclpy.init()
    node = rclpy.create_node('pair_plant')
    odom_pub = node.create_publisher(Odometry, 'odom', 10)
    clock_pub = node.create_publisher(Clock, '/clock', 10)
    state = {'k': 0, 'started': None}

    def publish() -> None:
        t = state['k'] * DT_NS
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = divmod(t, 1_000_000_000)
        odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
        clock = Clock()
        clock.clock = odom.header.stamp
        clock_pub.publish(clock)
        odom_pub.publish(odom)

    def on_cmd(msg: TwistStamped) -> None:
        if msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec != state['k'] * DT_NS:
            return
        state['k'] += 1
        if state['k'] == WARM_UP:
            state['started'] = time.perf_counter()
        if state['k'] < steps + WARM_UP:
            publish()

    node.create_subscription(TwistStamped, 'cmd_vel', on_cmd, 10)
    executor = _executor(kind)
    executor.add_node(node)
    while odom_pub.get_subscription_count() == 0 or node.count_publishers('cmd_vel') == 0:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)   # the controller's reader matched the writer's too
    publish()
    deadline = time.monotonic() + 120.0
    while state['k'] < steps + WARM_UP and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    elapsed = time.perf_counter() - state['started']
    print(f'steps_per_s {(state["k"] - WARM_UP) / elapsed:.1f}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def _controller(kind: str) -> None:
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    rclpy.init()
    node = rclpy.create_node('pair_controller')
    pub = node.create_publisher(TwistStamped, 'cmd_vel', 10)

    def on_odom(msg: Odometry) -> None:
        cmd = TwistStamped()
        cmd.header.stamp = msg.header.stamp
        cmd.header.frame_id = 'base_link'
        cmd.twist.linear.x = 0.1
        pub.publish(cmd)

    node.create_subscription(Odometry, 'odom', on_odom, 10)
    executor = _executor(kind)
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()


def measure(steps: int, kind: str, env) -> float:
    """Steps/s of the pair on ``env`` (a ROS_DOMAIN_ID of its own, localhost-only discovery)."""
    from nmr_sim.studies.process_runner import reap, signal_group, spawn
    me = [sys.executable, str(Path(__file__).resolve())]
    with tempfile.TemporaryDirectory() as logs:
        controller = spawn(me + ['--role', 'controller', '--executor', kind], env, Path(logs) / 'controller.log')
        try:
            plant = spawn(me + ['--role', 'plant', '--steps', str(steps), '--executor', kind], env,
                          Path(logs) / 'plant.log')
            reap(plant, 180.0)
        finally:
            signal_group(controller, signal.SIGINT)
            reap(controller, 10.0)
        out = (Path(logs) / 'plant.log').read_text()
    for line in out.splitlines():
        if line.startswith('steps_per_s '):
            return float(line.split()[1])
    raise RuntimeError(f'minimal pair printed no rate: {out[-1500:]}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--role', choices=('plant', 'controller', 'both'), default='both', help=argparse.SUPPRESS)
    parser.add_argument('--steps', type=int, default=3000, help='timed steps (after %d warm-up ones)' % WARM_UP)
    parser.add_argument('--executor', choices=('events', 'single'), default='events',
                        help="rclpy.experimental.EventsExecutor (the suite's) or SingleThreadedExecutor")
    opts = parser.parse_args(argv)
    if opts.role == 'plant':
        _plant(opts.steps, opts.executor)
    elif opts.role == 'controller':
        _controller(opts.executor)
    else:
        from nmr_sim.studies.process_runner import allocate_domain, node_environment
        with allocate_domain() as domain:
            print(f'{measure(opts.steps, opts.executor, {**os.environ, **node_environment(domain)}):.0f} steps/s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
