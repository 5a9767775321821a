import numpy as np
import pytest

from fbnt_ompl.descent.descent import extract_paths
from fbnt_ompl.core.validate import Validator, path_length

from helpers import empty_world

pytestmark = pytest.mark.usefixtures("seed_and_threads")  # torch seed 0, one thread: as in tests/field


def test_descent_joins_start_and_goal_along_short_valid_paths(empty_field):
    world = empty_world(40)
    rng = np.random.default_rng(5)
    s, g = rng.uniform(0.5, 3.5, size=(20, 2)), rng.uniform(0.5, 3.5, size=(20, 2))
    res = extract_paths(empty_field, s, g, step=0.03, max_steps=400)
    assert res.converged.mean() >= 0.9
    v = Validator(world, 0.1)
    for i, p in enumerate(res.paths):
        np.testing.assert_array_equal(p[0], s[i])
        np.testing.assert_array_equal(p[-1], g[i])
        if res.converged[i]:
            assert v(p, s[i], g[i]).valid
            assert path_length(p) < 1.2 * np.linalg.norm(s[i] - g[i]) + 0.1


def test_descent_of_already_met_query_is_trivial(empty_field):
    s = np.array([[1.0, 1.0]])
    res = extract_paths(empty_field, s, s + 0.01, step=0.03)
    assert res.converged.all() and res.steps[0] == 0 and len(res.paths[0]) == 2


def test_clearance_guard_keeps_descent_out_of_walls(empty_field):
    # the constant-speed field knows nothing of the wall at x = 2 m, so it heads straight through it
    from fbnt_ompl.descent.descent import ClearanceGuard

    from helpers import walls_world

    world = walls_world()
    s = np.column_stack([np.full(6, 1.5), np.linspace(1.5, 2.4, 6)])
    g = s + [1.2, 0.0]
    r, margin = 0.1, 0.03
    free = extract_paths(empty_field, s, g, step=0.03, max_steps=300)
    assert min(world.distance(p).min() for p in free.paths) < r  # unguarded: the robot enters the wall
    guard = ClearanceGuard.from_world(world, r, margin)
    res = extract_paths(empty_field, s, g, step=0.03, max_steps=300, guard=guard, keep_traces=True)
    for ends_s, ends_g in res.traces:
        for ends in (ends_s, ends_g):
            assert world.distance(ends).min() >= r + margin - 0.01  # every descent point keeps the margin
    assert not res.converged.any()  # the wall is in the way: they stall instead of cutting through


def test_clearance_guard_rejects_grid_of_other_dimension(small_house):
    import pytest

    from fbnt_ompl.descent.descent import ClearanceGuard

    guard = ClearanceGuard.from_world(small_house, 0.2)
    with pytest.raises(ValueError, match="2D but the points are 3D"):
        guard.compiled_args(3)


def test_fallback_retries_only_stalled_queries_one_sided(empty_field):
    from fbnt_ompl.descent.descent import ClearanceGuard

    from helpers import walls_world

    world = walls_world()
    guard = ClearanceGuard.from_world(world, 0.1, 0.03)
    s = np.array([[1.5, 1.8], [2.6, 3.3]])  # the first is blocked by the wall, the second is in the open
    g = np.array([[2.7, 1.8], [3.4, 3.5]])
    one = extract_paths(empty_field, s, g, max_steps=400, guard=guard)
    both = extract_paths(empty_field, s, g, max_steps=400, guard=guard, fallback=True)
    assert list(one.converged) == [False, True] and list(both.converged) == [False, True]
    assert both.steps[1] == one.steps[1] and both.mode[1] == 0  # solved by the bidirectional pass alone
    assert both.steps[0] > one.steps[0]  # the stalled one was descended again, start only and goal only
    for p, q0, q1 in zip(both.paths, s, g):
        np.testing.assert_array_equal(p[0], q0)
        np.testing.assert_array_equal(p[-1], q1)


def test_boundary_following_gets_round_a_wall_the_field_leaks_through(empty_field):
    """The constant-speed field knows no walls: its descent presses both ends on the wall of ``walls_world``.
    Following the wall's boundary takes them round its open end; without it the query stays stalled."""
    from helpers import walls_world

    from fbnt_ompl.descent.descent import ClearanceGuard, extract_paths

    w = walls_world()  # wall at x in [1.9, 2.1] m up to y = 2.8 m
    guard = ClearanceGuard.from_world(w, 0.1)
    s, g = np.array([[1.4, 1.2]]), np.array([[2.6, 1.2]])
    off = extract_paths(empty_field, s, g, guard=guard, fallback=True, follow=0)
    on = extract_paths(empty_field, s, g, guard=guard, fallback=True, follow=3)
    assert not off.converged[0]
    assert on.converged[0] and on.mode[0] == 3
    path = on.paths[0]
    assert (w.distance(path) >= 0.1).all()  # the robot (0.1 m) stays clear of the wall all the way
    assert path[:, 1].max() > 2.8  # it went round the wall's end


def test_clearance_and_normal_match_the_distance_grid():
    from helpers import walls_world

    from fbnt_ompl.descent.descent import ClearanceGuard

    w = walls_world()
    guard = ClearanceGuard.from_world(w, 0.1)
    pts = np.array([[1.7, 2.0], [2.5, 1.2], [3.2, 3.5]])
    c, n = guard.clearance_and_normal(pts)
    np.testing.assert_allclose(c, w.planning_grid(0.1).distance(pts) - 0.1, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    assert n[0, 0] < -0.9 and n[1, 0] > 0.9  # away from the wall at x = 2 m
