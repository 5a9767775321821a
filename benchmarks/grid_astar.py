"""Why gridastar searches with python-tcod: its compiled A* against scikit-image's ``MCP_Geometric`` on the same
costmap and queries.

    pip install scikit-image          # only this script needs it
    python benchmarks/grid_astar.py --maps small_house willow_garage building_31 atkinson_1f --queries 20

Both search the planning grid of :class:`fbnt_ompl.core.gridastar.CostMap` (cells cost ``1 / S*`` under the TSDF
speed, 8-connected): tcod by A* from the start's cell to the goal's (:meth:`CostMap.search`, path extraction
included), MCP by Dijkstra from the start until the goal's cell is settled, then its traceback. The costmap and
MCP's graph are built once per map, outside the timings (the costmap's build is printed: the planning grid, its
signed distance and speed, the moves); each query is timed alone, the two back to back. The
script prints the median per query of each, their ratio and the travel-time ratio of the two paths' costs.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import md_head, md_row
from fbnt_ompl.cli.commands import add_settings_arguments


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=["small_house", "willow_garage", "building_31", "atkinson_1f"])
    add_settings_arguments(ap, "queries", "robot_radius", "seed", queries=20)
    args = ap.parse_args()
    try:
        from skimage.graph import MCP_Geometric
    except ImportError:
        print("grid_astar: error: scikit-image is not installed (pip install scikit-image)", file=sys.stderr)
        return 2
    from fbnt_ompl.core.gridastar import COST_UNITS
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.ompl.planners.gridastar import build_costmap

    print(machine_line())
    print(f"{args.queries} seeded queries per map (seed {args.seed}), robot radius {args.robot_radius} m")
    print(md_head(["map", "planning cells", "costmap build [s]", "tcod A* median [ms]", "MCP_Geometric median [ms]",
                   "MCP / tcod", "path cost tcod / MCP (median)"]))
    for name in args.maps:
        world = load_map(name)  # fresh: the build includes the planning grid and its signed distance
        costmap = build_costmap(world, args.robot_radius)
        cost = np.where(costmap.cost > 0, costmap.cost / COST_UNITS, np.inf)  # [*shape] s/m, inf where blocked
        mcp = MCP_Geometric(cost, fully_connected=True)
        queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
        d = world.dim
        t_tcod, t_mcp, ratio = [], [], []
        for q in queries:
            a, b = costmap.cell(q[:d]), costmap.cell(q[d:])
            t0 = time.perf_counter()
            path = costmap.search(q[:d], q[d:])
            t_tcod.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            dist, _ = mcp.find_costs([a], [b], find_all_ends=True)
            trace = mcp.traceback(b)
            t_mcp.append(time.perf_counter() - t0)
            if path is not None and trace:
                ratio.append(_cost(costmap, path) / (dist[b] * costmap.grid.resolution))
        tt, tm = np.median(t_tcod) * 1e3, np.median(t_mcp) * 1e3
        print(md_row([name, f"{costmap.cost.size:,}", f"{costmap.build_s:.2f}", f"{tt:.1f}", f"{tm:.1f}",
                      f"{tm / tt:.1f}", f"{np.median(ratio) if ratio else float('nan'):.3f}"]), flush=True)
    return 0


def _cost(costmap, path: np.ndarray) -> float:
    """Travel time of a polyline on ``costmap``: each segment's length times its cells' mean cost (s/m), sampled at
    a tenth of a cell."""
    from fbnt_ompl.core.gridastar import COST_UNITS

    total = 0.0
    for p, q in zip(path[:-1], path[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(q - p) / costmap.grid.resolution * 10)))
        pts = p + np.linspace(0.0, 1.0, n)[:, None] * (q - p)  # [n, d]
        cells = np.clip(costmap.grid.to_cell(pts), 0, np.array(costmap.cost.shape) - 1)
        c = costmap.cost[tuple(cells.T)] / COST_UNITS
        total += float(np.linalg.norm(q - p) * np.nanmean(np.where(c > 0, c, np.nan)))
    return total


if __name__ == "__main__":
    sys.exit(main())
