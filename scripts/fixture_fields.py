"""Train the fields that tests load from ``tests/fixtures/`` instead of training them, by their recipes.

The recipes (world and config of each fixture) are ``RECIPES`` of ``tests/helpers.py``, which says why the
tests load committed checkpoints. Regenerate all of them (about a minute on two cores), or the ones named, then
re-measure the thresholds of the tests that use them (``scripts/measure_fixture_margins.py``)::

    .venv/bin/python scripts/fixture_fields.py [NAME ...]

``tests/test_fixture_fields.py`` checks that each committed checkpoint was made by its recipe (same config,
same map).
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from helpers import RECIPES, fixture_path  # noqa: E402


def make(name: str) -> Path:
    """Train fixture ``name`` by its recipe and save it (weights and config only)."""
    from fbnt_ompl.field.checkpoint import save_field
    from fbnt_ompl.train.trainer import train

    make_world, make_config = RECIPES[name]
    torch.manual_seed(0)
    torch.set_num_threads(1)
    world = make_world()
    model, res = train(world, make_config(), progress=False)
    path = fixture_path(name)
    save_field(path, model, world, extra={"fixture": name, "epochs": res.epochs, "best_loss": res.best_loss})
    return path


def main(argv: list[str]) -> int:
    """Make the fixtures named in ``argv`` (all without names)."""
    if any(a in ("-h", "--help") for a in argv):
        print(f"{__doc__}\nfixtures: {', '.join(RECIPES)}")
        return 0
    for name in argv or list(RECIPES):
        if name not in RECIPES:
            print(f"unknown fixture {name!r}; known: {', '.join(RECIPES)}", file=sys.stderr)
            return 2
        print(f"wrote {make(name)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
