"""No function of the three packages' sources is longer than 60 lines (issue 13)."""
import ast
from pathlib import Path

import pytest

LIMIT = 60
ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted(path for package in ('nmr_msgs_util', 'nmr_sim', 'nmr_controllers')
                 for path in (ROOT / package / package).rglob('*.py'))


def long_functions(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            if length > LIMIT:
                yield node.name, length


def _case(path: Path):
    return pytest.param(path, id=str(path.relative_to(ROOT)))


def test_sources_are_found():
    assert len(SOURCES) > 50


@pytest.mark.parametrize('path', [_case(p) for p in SOURCES])
def test_no_function_over_60_lines(path):
    assert list(long_functions(path)) == []
