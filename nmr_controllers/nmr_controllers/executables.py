"""One console script per law: `ros2 run nmr_controllers <law>` (all the same base node)."""
from nmr_controllers.node import ControllerNode
from nmr_msgs_util.node_main import run_node


def _main(law: str) -> int:
    return run_node(ControllerNode, law_name=law)


def geometric_tracker() -> int:
    return _main('geometric_tracker')


def kanayama_tracker() -> int:
    return _main('kanayama_tracker')


def smc_tracker() -> int:
    return _main('smc_tracker')


def smc_stabilizer() -> int:
    return _main('smc_stabilizer')


def hgo_smc_tracker() -> int:
    return _main('hgo_smc_tracker')
