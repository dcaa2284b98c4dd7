"""The committed generated/ is exactly what examples/ regenerate to (python -m designer.regenerate)."""

import pytest
from conftest import ROOT
from designer.regenerate import differences


@pytest.mark.slow
def test_generated_matches_regeneration():
    diffs = differences(ROOT)
    assert not diffs, f"generated/ is stale -- run `python -m designer.regenerate`: {diffs}"
