"""Subgoal graph: nodes per free piece of each subdomain, descent-validated edges, chains where a descent fails."""

import numpy as np
import pytest

from helpers import walls_world
from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.descent.descent import ClearanceGuard
from fbnt_ompl.descent.options import DescentOptions
from fbnt_ompl.field.kernels.fbnt import FastField
from fbnt_ompl.descent.subgoals import (_route, build_graph, chain, descend_or_chain, graph_from_dict, graph_to_dict,
                                      path_clear, path_length)

pytestmark = pytest.mark.usefixtures("seed_and_threads")  # torch seed 0, one thread: as in tests/field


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
    direct = descend_or_chain(fast, w, 0.1, guard, None, s, goal, DescentOptions(follow=0))
    chained = descend_or_chain(fast, w, 0.1, guard, g, s, goal, DescentOptions(follow=0))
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


def test_chain_drops_edges_that_fail_the_callers_check_and_routes_again(empty_field):
    """Edges built on the distance grid are checked against the caller's collision check when a chain uses
    them: one that fails is dropped for good and the chain takes another route (LazyPRM's rule)."""
    w, guard, fast, g = _setup(empty_field)
    s, goal = np.array([1.4, 1.2]), np.array([2.6, 1.2])
    links = [{int(v): np.stack([q, g.nodes[v]]) for v in g.near(q, fast.model.dec, 6)
              if path_clear(w, 0.1, np.stack([q, g.nodes[v]]))} for q in (s, goal)]
    seq = _route(g, *links)
    assert seq is not None and len(seq) >= 2  # the shortest chain uses at least one edge
    banned = (min(seq[:2]), max(seq[:2]))
    banned_path = g.edges[banned]

    def is_clear(p):  # a check stricter than the grid's: it rejects the first edge of the shortest chain
        return path_clear(w, 0.1, p) and not (p.shape == banned_path.shape and np.allclose(p, banned_path))

    n_edges = len(g.edges)
    found = chain(fast, w, 0.1, guard, g, s[None], goal[None], is_clear=is_clear)[0]
    assert banned not in g.edges and g.dropped == 1 and len(g.edges) == n_edges - 1
    assert g.verified and all(e in g.edges and is_clear(g.edges[e]) for e in g.verified)
    assert found is not None  # another chain round the wall exists
    mid = banned_path[len(banned_path) // 2]  # a point of the banned edge that no other path shares
    assert is_clear(found) and np.linalg.norm(found - mid, axis=1).min() > 1e-9
    np.testing.assert_allclose(found[0], s)
    np.testing.assert_allclose(found[-1], goal)


def test_dropping_edges_keeps_the_adjacency_equal_to_a_rebuild_and_copies_apart(empty_field):
    w, guard, fast, g = _setup(empty_field)
    copy = g.copy()
    before = {v: sorted(n) for v, n in g.adjacency.items()}
    for e in list(copy.edges)[::3]:
        copy.adjacency  # built before the drop: drop updates it in place
        copy.drop(e)
    kept = {v: sorted(n) for v, n in copy.adjacency.items() if n}
    rebuilt = copy.copy()  # a fresh adjacency from the remaining edges (their lengths reused)
    assert kept == {v: sorted(n) for v, n in rebuilt.adjacency.items()}
    assert {v: sorted(n) for v, n in g.adjacency.items()} == before  # the original graph keeps every edge
    for v, n in kept.items():
        for u, length in n:
            e = (min(u, v), max(u, v))
            assert e in copy.edges and length == pytest.approx(path_length(copy.edges[e]))
