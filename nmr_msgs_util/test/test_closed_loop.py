"""The one step order of every closed loop (``run_steps``), on a recording fake law and plant."""
from nmr_msgs_util.closed_loop import run_steps


class Law:
    def __init__(self, calls):
        self.calls = calls

    def reset(self):
        self.calls.append(('reset',))

    def compute(self, t, state, reference):
        self.calls.append(('compute', t, state, reference))
        return f'u{reference}'


def test_observe_n_plus_1_times_compute_and_actuate_n_times_in_order():
    calls = []
    run_steps(Law(calls), 3, 0.5, lambda: 'y', lambda k: k, lambda k: calls.append(('observe', k)),
              lambda k, out: calls.append(('actuate', k, out)))
    assert calls == [('reset',),
                     ('observe', 0), ('compute', 0.0, 'y', 0), ('actuate', 0, 'u0'),
                     ('observe', 1), ('compute', 0.5, 'y', 1), ('actuate', 1, 'u1'),
                     ('observe', 2), ('compute', 1.0, 'y', 2), ('actuate', 2, 'u2'),
                     ('observe', 3)]
