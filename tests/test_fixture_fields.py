"""The committed field checkpoints of tests/fixtures/ are what their recipes in tests/helpers.py make."""

import pytest

from fbnt_ompl.field.checkpoint import read_checkpoint, stored_config
from helpers import RECIPES, fixture_path


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_fixture_checkpoint_matches_its_recipe(name):
    make_world, make_config = RECIPES[name]
    data = read_checkpoint(fixture_path(name))
    # read as the loader reads it: a setting added since takes the value the field was trained with
    assert stored_config(data["config"]).to_dict() == make_config().to_dict(), (
        f"{fixture_path(name)} was trained with another config than its recipe: run "
        f"'.venv/bin/python scripts/fixture_fields.py {name}' and re-measure the thresholds of the tests that use it")
    assert data["map"]["fingerprint"] == make_world().fingerprint()
    assert data["method"] == make_config().method
