"""Subgoal graph: nodes per free piece of each subdomain, descent-validated edges, chains where a descent fails."""

import numpy as np

from fieldtest_helpers import walls_world
from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.field.descent import ClearanceGuard
from fbnt_ompl.field.fast import FastField
from fbnt_ompl.field.subgoals import (build_graph, descend_or_chain, graph_from_dict, graph_to_dict, path_clear,
                                      path_length)


def _setup(empty_field):
    w = walls_world()
    guard = ClearanceGuard.from_world(w, 0.1)
    fast = FastField(empty_field)
    return w, guard, fast, build_graph(fast, w, 0.1, guard)


def test_graph_nodes_are_free_and_edges_clear(empty_field):
    w, guard, fast, g = _setup(empty_field)
    assert len(g.nodes) >= 3
    assert (w.distance(g.nodes) >= 0.1).all()
    assert g.edges
    for (i, j), p in g.edges.items():
        assert i < j
        np.testing.assert_allclose(p[0], g.nodes[i], atol=1e-9)
        np.testing.assert_allclose(p[-1], g.nodes[j], atol=1e-9)
        assert path_clear(w, 0.1, p)


def test_chain_solves_what_the_direct_descent_cannot(empty_field):
    """The constant-speed field leaks through the wall; without following, only the chain gets round it."""
    w, guard, fast, g = _setup(empty_field)
    s, goal = np.array([[1.4, 1.2]]), np.array([[2.6, 1.2]])
    direct = descend_or_chain(fast, w, 0.1, guard, None, s, goal, follow=0)
    chained = descend_or_chain(fast, w, 0.1, guard, g, s, goal, follow=0)
    assert not direct.converged[0]
    assert chained.converged[0] and chained.mode[0] == 4
    p = chained.paths[0]
    np.testing.assert_allclose(p[0], s[0])
    np.testing.assert_allclose(p[-1], goal[0])
    assert path_clear(w, 0.1, p) and path_length(p) > 2 * 1.5  # round the wall's end at y = 2.8 m


def test_graph_round_trips_through_a_checkpoint(tmp_path, empty_field):
    w, guard, fast, g = _setup(empty_field)
    save_field(tmp_path / "m.pt", empty_field, w, extra={"subgoals": graph_to_dict(g, guard.margin)})
    back = graph_from_dict(load_field(tmp_path / "m.pt", w).meta["extra"]["subgoals"])
    np.testing.assert_allclose(back.nodes, g.nodes)
    assert set(back.edges) == set(g.edges)
    for k in g.edges:
        np.testing.assert_allclose(back.edges[k], g.edges[k], atol=1e-5)
