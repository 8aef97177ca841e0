"""Every new law: registered, frozen validated Gains with unit/description/range metadata."""
import dataclasses

import pytest

from nmr_controllers.interface import law_class, law_names

NEW_LAWS = ('kanayama_tracker', 'smc_tracker', 'hgo_smc_tracker', 'smc_stabilizer')


def test_new_laws_registered():
    assert set(NEW_LAWS) <= set(law_names())


@pytest.mark.parametrize('name', NEW_LAWS)
def test_gains_metadata_and_validation(name):
    cls = law_class(name)
    gains = cls.Gains()
    assert cls.measurement in ('odom', 'pose')
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(gains, dataclasses.fields(gains)[0].name, 0.0)
    for f in dataclasses.fields(gains):
        assert f.metadata['description'] and 'unit' in f.metadata
        if 'low' in f.metadata:
            assert f.metadata['low'] <= getattr(gains, f.name) <= f.metadata['high']
            with pytest.raises(ValueError):
                cls.Gains(**{f.name: f.metadata['high'] * 2 + 1.0})
    law = cls(gains)
    law.reset()
