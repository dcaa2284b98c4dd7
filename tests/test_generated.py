"""The committed generated/ is exactly what examples/ regenerate to (python tools/regenerate.py)."""

import importlib.util

import pytest
from conftest import EXAMPLE_CHECKS, EXAMPLES, ROOT, example_check_json


def _regenerate_tool():
    spec = importlib.util.spec_from_file_location("regenerate", ROOT / "tools" / "regenerate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@EXAMPLE_CHECKS
@pytest.mark.slow
def test_generated_matches_regeneration():
    for spec in sorted(EXAMPLES.glob("*.toml")):  # checked once per run; the build reads the results
        example_check_json(spec.stem)
    diffs = _regenerate_tool().differences(ROOT)
    assert not diffs, f"generated/ is stale -- run `python tools/regenerate.py`: {diffs}"
