"""Pairing of reference and reference_accel by stamp, in either order, with and without waiting."""
from nmr_msgs_util.reference_pairing import ReferencePairing


def test_accel_first_pairs_at_once_in_both_modes():
    for wait in (True, False):
        p = ReferencePairing()
        assert p.add_accel(10, 'a10') == []
        assert p.add_reference(10, 'r10', wait) == [(10, 'r10', 'a10')]


def test_waiting_reference_is_released_with_its_accel():
    p = ReferencePairing()
    assert p.add_reference(10, 'r10', wait=True) == []
    assert p.add_accel(10, 'a10') == [(10, 'r10', 'a10')]
    assert p.unpaired == 0


def test_real_time_uses_the_reference_at_once_and_again_paired():
    p = ReferencePairing()
    assert p.add_reference(10, 'r10', wait=False) == [(10, 'r10', None)]
    assert p.add_accel(10, 'a10') == [(10, 'r10', 'a10')]


def test_a_lost_accel_releases_the_reference_after_the_window():
    p = ReferencePairing(window=3)
    ready = [e for k in range(5) for e in p.add_reference(k, f'r{k}', wait=True)]
    # the fourth and fifth waiting references push the oldest ones out, unpaired
    assert ready == [(0, 'r0', None), (1, 'r1', None)]
    assert p.unpaired == 2
    assert p.add_accel(3, 'a3') == [(3, 'r3', 'a3')]


def test_window_overflow_in_real_time_only_forgets():
    p = ReferencePairing(window=2)
    for k in range(4):
        assert p.add_reference(k, f'r{k}', wait=False) == [(k, f'r{k}', None)]
    assert p.unpaired == 2
    assert p.add_accel(0, 'a0') == []  # forgotten: kept as an accel waiting for its reference


def test_retain_forgets_the_other_timeline():
    p = ReferencePairing()
    p.add_reference(5, 'old', wait=True)
    p.add_accel(7, 'old accel')
    p.add_reference(100, 'new', wait=True)
    p.retain(90, 110)
    assert p.add_accel(5, 'a5') == []
    assert p.add_reference(7, 'r7', wait=True) == []
    assert p.add_accel(100, 'a100') == [(100, 'new', 'a100')]
