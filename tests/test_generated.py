"""The committed generated/ is exactly what examples/ regenerate to (python tools/regenerate.py)."""

import importlib.util

import pytest
from conftest import ROOT


def _regenerate_tool():
    spec = importlib.util.spec_from_file_location("regenerate", ROOT / "tools" / "regenerate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_generated_matches_regeneration():
    diffs = _regenerate_tool().differences(ROOT)
    assert not diffs, f"generated/ is stale -- run `python tools/regenerate.py`: {diffs}"
