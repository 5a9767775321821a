"""Success by geodesic range, geodesic lengths, failure kinds and the failure figure on tiny maps."""

import json

import numpy as np
import pytest

from helpers import walls_world
from fbnt_ompl.evaluate.diagnose import KINDS, count_kinds, failure_kind
from fbnt_ompl.evaluate.report import RANGE_BINS, by_range, format_ranges, full_report
from fbnt_ompl.core.geodesic import geodesic_lengths

pytestmark = pytest.mark.usefixtures("seed_and_threads")  # torch seed 0, one thread: as in tests/field


def test_by_range_counts_each_bin():
    ok = np.array([True, False, True, True, False])
    lengths = np.array([1.0, 5.9, 7.0, 30.0, 80.0])
    rows = by_range(ok, lengths)
    assert [r["bin"] for r in rows] == ["0-6", "6-12", "12-25", "25-50", "50+"]
    assert [r["queries"] for r in rows] == [2, 1, 0, 1, 1]
    assert [r["solved"] for r in rows] == [1, 1, 0, 1, 0]
    assert rows[0]["success"] == 0.5 and rows[2]["success"] is None
    assert "12-25 m -" in format_ranges(rows)
    assert len(RANGE_BINS) == 6


def test_geodesic_goes_around_the_wall():
    w = walls_world()  # wall across x = 2 m up to y = 2.8 m
    s = np.array([[1.5, 1.5], [2.8, 3.5]])
    g = np.array([[2.5, 1.5], [3.5, 3.5]])
    d = geodesic_lengths(w, 0.1, s, g)
    straight = np.linalg.norm(g - s, axis=1)
    assert d[1] == pytest.approx(straight[1], rel=0.05)  # in the open: the straight line
    around = np.hypot(0.5, 3.05 - 1.5) * 2  # over the wall's end (robot radius 0.1 m + half a cell of margin)
    assert d[0] == pytest.approx(around, rel=0.08)


def test_failure_kinds(empty_field):
    w = walls_world()
    model = empty_field
    a, b = np.array([1.85, 1.0]), np.array([2.15, 1.0])  # pressed on both sides of the wall (a point robot)
    assert failure_kind(model, w, False, False, a, b) == "leak"
    assert failure_kind(model, w, True, False, a, b) == "collision"
    assert failure_kind(model, w, True, True, a, b) is None
    far = np.array([3.5, 1.0])
    assert failure_kind(model, w, False, False, a, far) == "wall stall"
    # 2x2 subdomains of the empty field: the map centre lies in all four overlaps
    assert failure_kind(model, w, False, False, np.array([2.6, 3.4]), np.array([3.0, 3.4])) in ("seam stall",
                                                                                                 "open stall")
    assert set(count_kinds(["leak", None, "leak"])) == set(KINDS)


@pytest.fixture
def disc_field(empty_field):
    """The constant-speed field, declared for a 0.1 m disc robot (the validator needs a positive radius)."""
    import copy

    m = copy.deepcopy(empty_field)
    m.cfg.robot_radius = 0.1
    return m


def test_full_report_has_range_bins_and_kinds(disc_field):
    from helpers import empty_world

    rep = full_report(disc_field, empty_world(40), n_queries=12, fmm_pairs=20)
    s = rep["success_guarded"]
    assert sum(r["queries"] for r in s["by_range"]) == 12
    assert sum(r["solved"] for r in s["by_range"]) == s["solved"]
    assert sum(s["failure_kinds"].values()) == 12 - s["solved"]
    assert len(rep["geodesic_m"]) == 12
    json.dumps(rep)  # plain data only


def test_diagnose_cli_writes_figures_and_summary(tmp_path, disc_field):
    import fbnt_ompl.cli.commands as cli
    from fbnt_ompl.field.checkpoint import save_field

    mp = tmp_path / "empty.map"
    mp.write_text("type octile\nheight 4\nwidth 4\nmap\n" + "....\n" * 4)
    from fbnt_ompl.core.maps import load_map

    w = load_map(str(mp), cell_size=1.0)
    save_field(tmp_path / "m.pt", disc_field, w)
    out = tmp_path / "diag"
    code = cli.main(["diagnose", str(mp), "--model", str(tmp_path / "m.pt"), "--queries", "5", "--out", str(out),
                     "--max-figures", "2"])
    assert code == 0
    summ = json.loads((out / "summary.json").read_text())
    assert summ["queries"] == 5 and len(summ["by_range"]) == 5
    assert len(summ["figures"]) == min(2, 5 - summ["solved"])


def test_report_quality_against_fmm(trained_room):
    world, model = trained_room
    rep = full_report(model, world, None, n_queries=12, fmm_pairs=0, chains=False, quality=True)
    assert rep["fmm_path"]["solved"] == 12
    assert rep["fmm_path"]["time_ratio_optimum"] == pytest.approx(1.0, abs=0.05)  # FMM's path is the optimum's
    assert rep["bound"]["pairs"] == 12 and 0.5 < rep["bound"]["median"] < 2.0
    for key in ("success", "success_field"):
        s = rep[key]
        q = s["quality"]
        assert q["queries"] <= s["solved"] and len(q["per_query"]) == 12
        if q["queries"]:
            assert q["time_ratio"]["median"] >= 0.97  # no valid path beats FMM's by more than its grid error
            assert q["length_ratio"]["median"] >= 0.97
    json.dumps(rep)  # the report stays JSON
