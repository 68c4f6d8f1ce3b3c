"""Manipulation planning on the constraint graph: planners (``sequence``, ``rrt``), path
validation, shortcuts, time parameterization and the plan file."""
