"""Subgoals from the subdomain adjacency: chain short descents where one long descent stalls (2D and 3D).

The learnt field is most reliable over short distances (a subdomain or two), and its failures grow
with the length of the query. This module builds, once per field, a sparse graph over the
decomposition: one node per connected piece of robot-free space inside each kept subdomain's core
cell (at its most open point), and an edge between nodes of the same or neighbouring core cells:
the straight segment where it is collision-free, else the bidirectional descent of the field (with
the planner's guard, fallback and boundary following) where it converges on a collision-free path;
the edge keeps that path and its length. A query
whose own descent failed is joined to the nodes around its start and its goal (by the straight
segment where it is collision-free, else by a descent of the field), and
the shortest chain through the graph (Dijkstra on path length) gives the path. Edges and links are
built against the map's distance grid and checked lazily against the caller's collision check (the
Validator, OMPL's motion checks) when a chain uses them, as LazyPRM does: an edge that fails is dropped
from the graph for good and the chain is routed again. Everything comes from the field and the map:
no travel times from a solver.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import logging
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy import ndimage

from fbnt_ompl.descent.descent import PATIENCE, ClearanceGuard, extract_paths
from fbnt_ompl.descent.options import DEFAULT_FOLLOW, DEFAULT_GUARD, DescentOptions
from fbnt_ompl.field.kernels.fbnt import FastField
from fbnt_ompl.core.paths import path_length
from fbnt_ompl.core.sdf import segment_clear_batch, world_grid
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


def path_clear(world: GridWorld, robot_radius: float, path: np.ndarray, step: float | None = None) -> bool:
    """True when the robot keeps clear of obstacles along the polyline ``path [n, d]``: the interpolated distance
    grid at least ``robot_radius`` at points at most ``step`` metres apart (default half a cell), in one compiled
    call (:func:`~fbnt_ompl.core.sdf.segment_clear_batch`)."""
    p = np.ascontiguousarray(path, dtype=float).reshape(-1, world.dim)
    if len(p) < 2:
        return bool(len(p) == 0 or world.distance(p)[0] >= robot_radius)
    return bool(segment_clear_batch(p[:-1], p[1:], float(step or 0.5 * world.resolution), float(robot_radius),
                                    *world_grid(world)).all())


@dataclass
class SubgoalGraph:
    """Nodes ``[m, d]`` (metres), their core cells, and descent-validated edges with their paths."""

    nodes: np.ndarray
    """Node positions ``[m, d]`` in metres."""
    cells: np.ndarray
    """Core-cell grid index of each node ``[m, d]``."""
    edges: dict = field(default_factory=dict)
    """``{(i, j): path [n, d]}`` for i < j, path from node i to node j."""
    build_s: float = 0.0
    """Seconds the build took."""
    verified: set = field(default_factory=set)
    """Edges ``(i, j)`` that passed the caller's collision check in :func:`chain` (checked once)."""
    dropped: int = 0
    """Edges removed because they failed the caller's collision check."""

    _adjacency: dict | None = None
    _csr: tuple | None = None
    _lengths: dict = field(default_factory=dict)
    """``{(i, j): path length in metres}`` of the edges measured so far (shared by copies: the paths are)."""

    @property
    def adjacency(self) -> dict:
        """``{node: [(neighbour, path length in metres)]}`` (computed once; :meth:`drop` keeps it up to date)."""
        if self._adjacency is None:
            adj: dict[int, list] = {}
            for e, p in self.edges.items():
                w = self._lengths.get(e)
                if w is None:
                    w = self._lengths[e] = path_length(p)
                i, j = e
                adj.setdefault(i, []).append((j, w))
                adj.setdefault(j, []).append((i, w))
            self._adjacency = adj
        return self._adjacency

    @property
    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:attr:`adjacency` as compressed rows ``indptr [m + 1]``, ``indices``, ``weights`` (each node's neighbours
        in the same order; made again after :meth:`drop`)."""
        if self._csr is None:
            adj = self.adjacency
            m = len(self.nodes)
            counts = np.array([len(adj.get(v, ())) for v in range(m)], np.int64)
            indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
            flat = [uw for v in range(m) for uw in adj.get(v, ())]
            self._csr = (indptr, np.array([u for u, _ in flat], np.int64).reshape(-1),
                         np.array([w for _, w in flat], float).reshape(-1))
        return self._csr

    def copy(self) -> "SubgoalGraph":
        """A copy whose edges can be dropped without touching this graph's (the paths and their lengths are shared,
        read-only)."""
        out = SubgoalGraph(self.nodes, self.cells, dict(self.edges), self.build_s)
        out._lengths = self._lengths
        return out

    def drop(self, edge: tuple) -> None:
        """Remove ``edge (i, j)``, i < j, from the graph (it failed the caller's collision check)."""
        if self.edges.pop(edge, None) is not None:
            self.dropped += 1
            self._csr = None
            if self._adjacency is not None:  # out of both ends' lists, not a rebuild of every node's
                i, j = edge
                self._adjacency[i] = [(u, w) for u, w in self._adjacency.get(i, ()) if u != j]
                self._adjacency[j] = [(u, w) for u, w in self._adjacency.get(j, ()) if u != i]

    def near(self, q: np.ndarray, dec, k: int) -> np.ndarray:
        """Up to ``k`` nodes in the core cell of ``q [d]`` and its neighbours, nearest first."""
        cell = np.clip(np.floor((q - dec.lo) / dec.cell).astype(int), 0, dec.counts - 1)
        close = np.nonzero(np.abs(self.cells - cell).max(1) <= 1)[0]
        order = np.argsort(np.linalg.norm(self.nodes[close] - q, axis=1))
        return close[order[:k]]


def _descend_pairs(fast: FastField, a: np.ndarray, b: np.ndarray, guard: ClearanceGuard, step: float,
                   max_steps: int, should_stop=None):
    """Short descents between nearby points (node to node, query end to node): patience of 100 steps."""
    return extract_paths(fast, a, b, step=step, max_steps=max_steps, guard=guard, fallback=True, patience=100,
                         follow=DEFAULT_FOLLOW if a.shape[1] == 2 else 0, follow_length=8.0, should_stop=should_stop)


def build_graph(fast: FastField, world: GridWorld, robot_radius: float, guard: ClearanceGuard, step: float = 0.03,
                max_steps: int = 500, min_area: float = 0.05) -> SubgoalGraph:
    """The subgoal graph of a field (see the module docstring); ``min_area`` (m^2) drops tiny free pieces."""
    t0 = time.perf_counter()
    dec = fast.model.dec
    grid = world.planning_grid(robot_radius)
    free = grid.robot_free_mask(robot_radius)
    clear = grid.signed_distance_grid
    centres = grid.cell_centres()  # [*shape, d]
    nodes, cells = [], []
    cell_area = grid.resolution ** grid.dim
    for g in dec.kept:
        lo = dec.lo + g * dec.cell
        hi = lo + dec.cell
        a = np.clip(np.ceil((lo - grid.origin) / grid.resolution - 0.5), 0, free.shape).astype(int)
        b = np.clip(np.ceil((hi - grid.origin) / grid.resolution - 0.5), 0, free.shape).astype(int)
        box = tuple(slice(i, j) for i, j in zip(a, b))
        lab, n = ndimage.label(free[box], structure=np.ones((3,) * grid.dim, bool))
        for c in range(1, n + 1):
            piece = lab == c
            if piece.sum() * cell_area < min_area:
                continue
            best = np.unravel_index(np.argmax(np.where(piece, clear[box], -np.inf)), piece.shape)
            nodes.append(centres[box][best])
            cells.append(g)
    nodes_a = np.array(nodes, float).reshape(-1, world.dim)
    cells_a = np.array(cells, np.int64).reshape(-1, world.dim)
    pairs = [(i, j) for i, j in itertools.combinations(range(len(nodes_a)), 2)
             if np.abs(cells_a[i] - cells_a[j]).max() <= 1]
    graph = SubgoalGraph(nodes_a, cells_a)
    hidden = []
    for i, j in pairs:  # nodes in sight of each other: the straight segment is the edge
        seg = np.stack([nodes_a[i], nodes_a[j]])
        if path_clear(world, robot_radius, seg):
            graph.edges[(i, j)] = seg
        else:
            hidden.append((i, j))
    if hidden:
        ii, jj = np.array(hidden).T
        # the edges are descents with eq. 9's moves, whatever the planner's stride (as the chains' links)
        edge_guard = guard if guard is None else dataclasses.replace(guard, stride=1.0)
        res = _descend_pairs(fast, nodes_a[ii], nodes_a[jj], edge_guard, step, max_steps)
        for k, (i, j) in enumerate(hidden):
            if res.converged[k] and path_clear(world, robot_radius, res.paths[k]):
                graph.edges[(i, j)] = res.paths[k]
    graph.build_s = time.perf_counter() - t0
    log.info("subgoal graph: %d nodes, %d of %d candidate edges kept (%.1f s)", len(nodes_a), len(graph.edges),
             len(pairs), graph.build_s)
    return graph


@njit(cache=True)
def _dijkstra(indptr, indices, weights, src_v, src_d, dst_v, dst_d, n):
    """:func:`_route`'s search on the adjacency ``indptr, indices, weights`` (CSR, ``n`` nodes; each node's
    neighbours in :attr:`SubgoalGraph.adjacency`'s order): from the start's links ``src_v, src_d`` (nodes, metres)
    to the goal's ``dst_v, dst_d``; the best last node (-1: none) and every node's predecessor (-1: a start link)."""
    dist = np.full(n, np.inf)
    to_goal = np.full(n, np.inf)
    prev = np.full(n, -1, np.int64)
    for j in range(len(dst_v)):
        to_goal[dst_v[j]] = dst_d[j]
    heap = [(src_d[0], src_v[0])]
    heap.pop()
    for j in range(len(src_v)):
        dist[src_v[j]] = src_d[j]
        heap.append((src_d[j], src_v[j]))
    heapq.heapify(heap)
    best, best_v = np.inf, -1
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        if d > dist[v] or d >= best:
            continue
        if to_goal[v] < np.inf and d + to_goal[v] < best:
            best, best_v = d + to_goal[v], v
        for e in range(indptr[v], indptr[v + 1]):
            u, w = indices[e], weights[e]
            if d + w < dist[u]:
                dist[u] = d + w
                prev[u] = v
                heapq.heappush(heap, (d + w, u))
    return best_v, prev


def _route(graph: SubgoalGraph, src: dict, dst: dict) -> list | None:
    """Shortest chain (Dijkstra on path length, compiled: :func:`_dijkstra`) from links ``src {node: path from the
    start}`` to ``dst {node: path from the goal}``: the node sequence (first joined to the start, last to the goal)
    or None."""
    if not src or not dst:
        return None
    indptr, indices, weights = graph.csr
    src_v = np.fromiter(src.keys(), np.int64, len(src))
    dst_v = np.fromiter(dst.keys(), np.int64, len(dst))
    src_d = np.array([path_length(p) for p in src.values()])
    dst_d = np.array([path_length(p) for p in dst.values()])
    best_v, prev = _dijkstra(indptr, indices, weights, src_v, src_d, dst_v, dst_d, len(graph.nodes))
    if best_v < 0:
        return None
    seq = [int(best_v)]
    while prev[seq[-1]] >= 0:
        seq.append(int(prev[seq[-1]]))
    return seq[::-1]


def _edge_path(graph: SubgoalGraph, a: int, b: int) -> np.ndarray:
    """The stored path of the edge between nodes ``a`` and ``b``, oriented from a to b."""
    return graph.edges[(a, b)] if a < b else graph.edges[(b, a)][::-1]


def _checked_route(graph: SubgoalGraph, src: dict, dst: dict, is_clear, max_routes: int = 50) -> np.ndarray | None:
    """The joined path of the shortest chain whose links and edges all pass ``is_clear(path [n, d])``.

    Links and edges of a chain are checked lazily, once each: an edge that fails is dropped from the
    graph (:meth:`SubgoalGraph.drop`), a link that fails from ``src``/``dst``; then the chain is routed
    again, at most ``max_routes`` times.
    """
    for _ in range(max_routes):
        seq = _route(graph, src, dst)
        if seq is None:
            return None
        ok = True
        if not is_clear(src[seq[0]]):
            del src[seq[0]]
            ok = False
        if not is_clear(dst[seq[-1]]):
            del dst[seq[-1]]
            ok = False
        for a, b in zip(seq[:-1], seq[1:]):
            e = (min(a, b), max(a, b))
            if e in graph.verified:
                continue
            if is_clear(graph.edges[e]):
                graph.verified.add(e)
            else:
                graph.drop(e)
                ok = False
        if ok:
            parts = [src[seq[0]]] + [_edge_path(graph, a, b)[1:] for a, b in zip(seq[:-1], seq[1:])]
            parts.append(dst[seq[-1]][::-1][1:])
            return np.concatenate(parts)
    return None


def chain(fast: FastField, world: GridWorld, robot_radius: float, guard: ClearanceGuard, graph: SubgoalGraph,
          starts: np.ndarray, goals: np.ndarray, step: float = 0.03, max_steps: int = 500, k: int = 6,
          should_stop=None, is_clear=None) -> list:
    """Paths ``[n_i, d]`` for queries ``starts, goals [n, d]`` through the graph; None where no chain was found.

    Each end links to up to ``k`` nodes around it: first only those in sight (straight segments); for the
    queries that finds no chain, the hidden ones too, by descents of the field. ``is_clear(path [n, d])``
    is the collision check the chain's links and edges must pass (checked lazily; default
    :func:`path_clear` on the distance grid).
    """
    if is_clear is None:
        def is_clear(p):
            return path_clear(world, robot_radius, p)
    dec = fast.model.dec
    n = len(starts)
    out: list = [None] * n
    if len(graph.nodes) == 0 or n == 0:
        return out
    links = [({}, {}) for _ in range(n)]  # per query: {node: path} from the start, from the goal
    hidden = []  # (query, side 0 start / 1 goal, node) not in sight
    for qi in range(n):
        for side, q in ((0, starts[qi]), (1, goals[qi])):
            for v in graph.near(q, dec, k):
                seg = np.stack([q, graph.nodes[v]])
                if path_clear(world, robot_radius, seg):
                    links[qi][side][int(v)] = seg
                else:
                    hidden.append((qi, side, int(v)))
    for qi in range(n):
        out[qi] = _checked_route(graph, *links[qi], is_clear)
    hidden = [h for h in hidden if out[h[0]] is None]
    if not hidden or (should_stop is not None and should_stop()):
        return out
    lk = np.array(hidden, np.int64)
    ends = np.where(lk[:, 1:2] == 0, starts[lk[:, 0]], goals[lk[:, 0]])
    # the links are short descents near walls and nodes, with eq. 9's moves (the graph's edges were built so)
    link_guard = guard if guard is None else dataclasses.replace(guard, stride=1.0)
    res = _descend_pairs(fast, ends, graph.nodes[lk[:, 2]], link_guard, step, max_steps, should_stop)
    for e, (qi, side, v) in enumerate(hidden):
        if res.converged[e] and path_clear(world, robot_radius, res.paths[e]):
            links[qi][side][v] = res.paths[e]
    for qi in set(lk[:, 0].tolist()):
        out[qi] = _checked_route(graph, *links[qi], is_clear)
    return out


def descend_or_chain(fast: FastField, world: GridWorld, robot_radius: float, guard: ClearanceGuard,
                     graph: SubgoalGraph | None, starts: np.ndarray, goals: np.ndarray,
                     options: DescentOptions = DescentOptions(), should_stop=None, keep_traces: bool = False,
                     is_valid=None, is_clear=None, refiner=None):
    """The planner's descent with ``options`` (step, tolerance, budget, fallback, following; ``guard`` is the
    :class:`~fbnt_ompl.descent.descent.ClearanceGuard` the caller built for ``options.guard``, ``graph`` the subgoal
    graph or None). Without ``graph``: :func:`~fbnt_ompl.descent.descent.extract_paths` with the guard, fallback and
    following. With it: the bidirectional descent alone, then for the queries it did not solve a chain through
    ``graph``, then for those still unsolved the one-sided fallback and boundary following.

    ``is_valid(i, path)`` is the caller's collision check of query ``i``'s path (the Validator, OMPL's motion
    checks); without it :func:`path_clear` on the distance grid decides. ``is_clear(path)`` is the same check
    for a piece of a path (a chain's edges and links, see :func:`chain`); without it :func:`path_clear`.
    ``refiner`` is the :class:`~fbnt_ompl.descent.refine.PathRefiner` the caller built for ``options.refine``
    (None: no refinement): every converged path that passes ``is_valid`` is then replaced by its refinement where
    that is faster and passes ``is_valid`` too.

    Returns the :class:`~fbnt_ompl.descent.descent.DescentResult`; chained queries count as converged and
    have ``mode`` 4 (their traces stay those of the failed direct descent).
    """
    check = is_valid or (lambda i, p: path_clear(world, robot_radius, p))
    res = _descend_or_chain(fast, world, robot_radius, guard, graph, starts, goals, options, should_stop,
                            keep_traces, check, is_clear)
    res.refined = np.zeros(len(res.paths), bool)
    if refiner is None or not options.refine:
        return res
    for i, p in enumerate(res.paths):
        if not res.converged[i]:
            continue
        if should_stop is not None and should_stop():
            break
        if check(i, p):
            new = refiner.refine(p, lambda c, i=i: check(i, c))
            res.refined[i] = new is not p
            res.paths[i] = new
    return res


FIRST_PATIENCE = 50
"""Steps without progress after which the first, bidirectional descent of a query stalls when a subgoal graph
follows: a stalled query is chained sooner (and descended again with
:data:`~fbnt_ompl.descent.descent.PATIENCE`, fallback and following, if no chain is found). 50 rather than 100: the
planner's median time 0.83-0.92x on the maps of 450 m^2 and more, the same on the house-size maps, every query
still solved, travel time unchanged at the median on every suite map (benchmarks/README.md, "Query speed")."""


def _descend_or_chain(fast, world, robot_radius, guard, graph, starts, goals, options, should_stop, keep_traces,
                      check, is_clear):
    """:func:`descend_or_chain` before refinement; ``check(i, path)`` is the caller's check (or the grid's)."""
    step, fallback, follow = options.step, options.fallback, options.follow

    def direct(a, b, full):
        return extract_paths(fast, a, b, step=step, tol=options.tol, max_steps=options.max_steps,
                             should_stop=should_stop, guard=guard, fallback=fallback and full,
                             follow=follow if full else 0, keep_traces=keep_traces,
                             patience=PATIENCE if full or graph is None else FIRST_PATIENCE)

    if graph is None:
        return direct(starts, goals, True)
    res = direct(starts, goals, False)  # the bidirectional descent alone first: cheap, and enough for most queries
    todo = [i for i in range(len(res.paths)) if not (res.converged[i] and check(i, res.paths[i]))]
    if not todo or (should_stop is not None and should_stop()):
        return res
    found = chain(fast, world, robot_radius, guard, graph, starts[todo], goals[todo], step=step,
                  should_stop=should_stop, is_clear=is_clear)
    for i, p in zip(todo, found):
        if p is not None and check(i, p):
            res.paths[i], res.converged[i], res.mode[i] = p, True, 4
    rest = [i for i in todo if res.mode[i] != 4]
    if rest and (fallback or follow) and not (should_stop is not None and should_stop()):
        again = direct(starts[rest], goals[rest], True)  # where no chain was found: fallback and following
        for j, i in enumerate(rest):
            if again.converged[j] and check(i, again.paths[j]):
                res.paths[i], res.converged[i], res.mode[i] = again.paths[j], True, again.mode[j]
                res.steps[i] += again.steps[j]
                if keep_traces:
                    res.traces[i] = again.traces[j]
    return res


def graph_to_dict(graph: SubgoalGraph, guard_margin: float) -> dict:
    """Checkpoint form of a graph (tensors and ints only: ``torch.load(weights_only=True)`` reads it back)."""
    import torch

    keys = sorted(graph.edges)
    paths = [graph.edges[k] for k in keys]
    lens = [len(p) for p in paths]
    d = graph.nodes.shape[1]
    return {"nodes": torch.as_tensor(graph.nodes, dtype=torch.float64),
            "cells": torch.as_tensor(graph.cells, dtype=torch.int64),
            "edges": torch.as_tensor(np.array(keys, np.int64).reshape(-1, 2)),
            "lengths": torch.as_tensor(np.array(lens, np.int64)),
            "points": torch.as_tensor(np.concatenate(paths) if paths else np.empty((0, d)), dtype=torch.float32),
            "guard_margin": float(guard_margin), "build_s": float(graph.build_s)}


def graph_from_dict(data: dict) -> SubgoalGraph:
    """Inverse of :func:`graph_to_dict` (its tensors, or their numpy copies: :func:`~fbnt_ompl.field.checkpoint.
    read_checkpoint_np`)."""
    pts = np.asarray(data["points"], np.float64)
    lengths = np.asarray(data["lengths"], np.int64)
    ends = np.cumsum(lengths)
    starts = ends - lengths
    edges = {(int(i), int(j)): pts[a:b] for (i, j), a, b in zip(np.asarray(data["edges"], np.int64), starts, ends)}
    return SubgoalGraph(np.asarray(data["nodes"], np.float64), np.asarray(data["cells"], np.int64), edges,
                        float(data.get("build_s", 0.0)))


def field_graph(model, world: GridWorld, guard: ClearanceGuard | None = None, step: float = 0.03) -> SubgoalGraph:
    """The subgoal graph of a trained field: the one stored in its checkpoint when it was built with the same guard
    margin, else built now (with ``guard``, default the planner's default guard)."""
    r = model.cfg.robot_radius
    guard = guard or ClearanceGuard.from_world(world, r, DEFAULT_GUARD)
    cached = ((getattr(model, "meta", None) or {}).get("extra") or {}).get("subgoals")
    if cached is not None and abs(float(cached.get("guard_margin", -1)) - guard.margin) < 1e-12:
        return graph_from_dict(cached)
    return build_graph(model.fast, world, r, guard, step=step)
