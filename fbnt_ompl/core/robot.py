"""The robot every planner, field and benchmark plans for when none is given: a disc (a sphere in 3D) of radius
:data:`ROBOT_RADIUS`. A module of its own, free of heavy imports, so that the command line can name the default
before it loads numpy."""

ROBOT_RADIUS = 0.2
"""The robot disc/sphere radius in metres wherever none is given (a TurtleBot-sized disc): configs, commands,
sweeps, benchmarks."""
