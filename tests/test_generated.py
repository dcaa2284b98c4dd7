"""The committed generated/ is exactly what examples/ regenerate to (python -m designer.regenerate)."""

from conftest import ROOT
from designer.regenerate import differences


def test_generated_matches_regeneration():
    diffs = differences(ROOT)
    assert not diffs, f"generated/ is stale -- run `python -m designer.regenerate`: {diffs}"
