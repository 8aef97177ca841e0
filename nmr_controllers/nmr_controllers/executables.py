"""One console script per law of ``law_table``: `ros2 run nmr_controllers <law>` (all the same base node).

``setup.py`` maps ``<law> = nmr_controllers.executables:<law>`` for every row of the table.
"""
from nmr_controllers.law_table import names


def _entry(law: str):
    def main() -> int:
        from nmr_controllers.node import ControllerNode
        from nmr_msgs_util.node_main import run_node
        return run_node(ControllerNode, law_name=law)
    main.__name__ = main.__qualname__ = law
    main.__doc__ = f'`ros2 run nmr_controllers {law}`: the controller node running law {law!r}.'
    return main


for _law in names():
    globals()[_law] = _entry(_law)
