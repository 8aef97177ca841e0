"""The studies: what orchestrates runs of the simulator (no physics here).

``scenario`` (a closed loop as node processes), ``process_runner`` (starting
and stopping them), ``demo``, ``reproduce`` (with ``paper_cases`` and
``paper_figures``), ``sweep``, ``monte_carlo``, ``fleet`` and their shared
command-line options (``cli``). The simulator they drive is the rest of
``nmr_sim``: ``plant``, ``reference``, ``core_loop``, ``batch`` and the two nodes.
"""
