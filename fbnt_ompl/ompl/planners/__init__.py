"""Planners, all OMPL ``ob.Planner`` instances sharing one validity checker.

``make_planner(name, ss, ...)`` builds any of :data:`PLANNERS` for a ``SimpleSetup`` made by
:func:`fbnt_ompl.ompl.setup.make_simple_setup`.
"""

from fbnt_ompl.ompl.planners.base import status_name
from fbnt_ompl.ompl.planners.sampling import PLANNERS, make_planner, plan_query

__all__ = ["PLANNERS", "make_planner", "plan_query", "status_name"]
