import numpy as np

from fbnt_ompl.field.descent import extract_paths
from fbnt_ompl.validate import Validator, path_length

from fieldtest_helpers import empty_world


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
