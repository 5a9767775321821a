"""Longer descent moves where the clearance allows (``ClearanceGuard.stride``): they never leave the free space that
the clearance grid guarantees, and the descent still joins its ends."""

import numpy as np
import pytest

from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.descent.descent import ClearanceGuard, extract_paths

pytestmark = pytest.mark.usefixtures("seed_and_threads")

ROBOT = 0.1
"""Robot radius of these tests in metres."""


def random_boxes(seed: int) -> GridWorld:
    """4 x 4 m at 0.05 m (the empty field's square) with five random boxes of 0.2-0.8 m."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((80, 80), bool)
    for _ in range(5):
        x, y = rng.integers(5, 70, 2)
        w, h = rng.integers(4, 16, 2)
        occ[x:x + w, y:y + h] = True
    return GridWorld(occupied=occ, resolution=0.05, origin=np.zeros(2), name=f"boxes{seed}")


def free_ends(world: GridWorld, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points at least 0.1 m clear of the robot's obstacles."""
    pts = rng.uniform(0.2, 3.8, size=(20 * n, 2))
    return pts[world.distance(pts) > ROBOT + 0.1][:n]


def segment_clearance(world: GridWorld, path: np.ndarray, spacing: float = 0.005) -> float:
    """Least robot clearance (metres) along the straight pieces of ``path [m, 2]``, sampled every ``spacing``."""
    worst = np.inf
    for a, b in zip(path[:-1], path[1:]):
        k = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        pts = a + np.linspace(0.0, 1.0, k)[:, None] * (b - a)
        worst = min(worst, float(world.distance(pts).min()) - ROBOT)
    return worst


@pytest.mark.parametrize("seed", range(6))
def test_long_moves_stay_in_the_free_space_the_clearance_grid_guarantees(empty_field, seed):
    # the constant-speed field knows no obstacle: its descent heads straight into the boxes, the guard stops it
    world = random_boxes(seed)
    rng = np.random.default_rng(100 + seed)
    s, g = free_ends(world, 12, rng), free_ends(world, 12, rng)
    n = min(len(s), len(g))
    s, g = s[:n], g[:n]
    out = {}
    for stride in (1.0, 20.0):
        guard = ClearanceGuard.from_world(world, ROBOT, 0.03, stride=stride)
        res = extract_paths(empty_field, s, g, step=0.03, max_steps=600, guard=guard, keep_traces=True)
        worst = np.inf
        for ends_s, ends_g in res.traces:
            for ends in (ends_s, ends_g):
                worst = min(worst, segment_clearance(world, ends))
        moves = np.concatenate([np.linalg.norm(np.diff(e, axis=0), axis=1) for t in res.traces for e in t])
        out[stride] = worst, moves.max(), res
    worst_fixed, longest_fixed, _ = out[1.0]
    worst, longest, res = out[20.0]
    assert longest > 3 * longest_fixed  # the strides did lengthen moves in open space
    # every move of every end stays clear: the half-clearance bound, up to the planning grid's interpolation of the
    # distance (half a cell of the collision model's, ClearanceGuard), as eq. 9's fixed moves
    assert worst >= min(0.0, worst_fixed) - 0.025
    assert res.converged.mean() >= out[1.0][2].converged.mean() - 0.1


def test_long_moves_do_not_pass_the_other_end(empty_field):
    world = GridWorld(occupied=np.zeros((80, 80), bool), resolution=0.05, origin=np.zeros(2), name="open")
    s = np.array([[1.0, 2.0], [0.5, 0.5]])
    g = np.array([[3.0, 2.0], [3.5, 3.5]])
    guard = ClearanceGuard.from_world(world, ROBOT, 0.03, stride=50.0)
    res = extract_paths(empty_field, s, g, step=0.03, max_steps=400, guard=guard, keep_traces=True)
    assert res.converged.all()
    fixed = extract_paths(empty_field, s, g, step=0.03, max_steps=400,
                          guard=ClearanceGuard.from_world(world, ROBOT, 0.03))
    assert (res.steps < fixed.steps / 3).all()
    for i, (ends_s, ends_g) in enumerate(res.traces):
        # the ends approach monotonically along the segment: neither runs past the other
        gap = np.linalg.norm(ends_s - ends_g, axis=1)
        assert np.all(np.diff(gap) < 1e-9)
