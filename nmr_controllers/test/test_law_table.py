"""The one law table: every list of law names derives from it."""
import inspect

import pytest

from nmr_controllers import executables, law_table
from nmr_controllers.interface import law_class, law_names


def test_registry_is_the_table():
    assert law_names() == sorted(row.name for row in law_table.LAWS)
    for row in law_table.LAWS:
        cls = law_class(row.name)
        assert cls.__name__ == row.law and cls.__module__ == f'nmr_controllers.laws.{row.module}'


def test_every_law_has_an_executable_of_its_name():
    for row in law_table.LAWS:
        main = getattr(executables, row.executable)
        assert callable(main) and not inspect.signature(main).parameters


def test_batch_forms_follow_the_batch_column():
    assert law_table.batch_names() == tuple(row.name for row in law_table.LAWS if row.batch)
    for name in law_table.batch_names():
        law = law_table.batch_law(name, 3)
        assert law.name == name and law.n == 3
        assert law_table.batch_class(name).__module__ == law_class(name).__module__
    with pytest.raises(ValueError, match='no batch form'):
        law_table.batch_law('smc_stabilizer', 2)
    with pytest.raises(ValueError, match='unknown law'):
        law_class('no_such_law')

