"""Validated parameter dataclasses refuse bad values with the field's name and range."""
from dataclasses import dataclass

import numpy as np
import pytest

from nmr_msgs_util.gains import choice, gain, validate


@dataclass(frozen=True)
class Example:
    k: float = gain(1.0, 0.0, 10.0, '1/s', 'a gain')
    mode: str = choice('a', ('a', 'b'), 'a mode')

    def __post_init__(self):
        validate(self)


def test_defaults_and_numpy_floats_are_accepted():
    assert Example().k == 1.0
    assert Example(k=np.float64(2.5)).k == 2.5
    assert Example(k=3).k == 3  # an int is a number


@pytest.mark.parametrize('value', [-0.1, 10.5, float('nan'), float('inf')])
def test_out_of_range_names_the_field_and_range(value):
    with pytest.raises(ValueError, match=r'k=.* is outside \[0.0, 10.0\] 1/s'):
        Example(k=value)


def test_wrong_type_and_bad_choice():
    with pytest.raises(ValueError, match="k='fast' is not a number"):
        Example(k='fast')
    with pytest.raises(ValueError, match=r"mode='c' is not one of \['a', 'b'\]"):
        Example(mode='c')
