"""Paths from a field: bidirectional descent of T (paper eq. 9) with its aids (clearance guard, one-sided fallback,
boundary following) and subgoal chains through the subdomain graph."""
