"""Sweeps: a declarative spec of trainings (maps x seeds x configs) and benchmarks (maps x planners x query
shards), run as Ray tasks, resumable, merged into the results a serial run writes (``fbnt-ompl sweep``).

:mod:`.spec` reads the spec, :mod:`.tasks` turns it into keyed tasks and does their work, :mod:`.run` runs them
on Ray and merges the benchmark shards.
"""
