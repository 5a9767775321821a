"""The core: worlds and maps, collision, validation, paths, queries, geodesics, figures, shipped data.

Nothing here loads torch or OMPL (checked by ``tests/test_layers.py``), so maps, the collision checker and the
validator work without either.
"""
