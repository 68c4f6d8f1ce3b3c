"""The manipulation planners: ``sequence`` (a search over transition sequences, then one
leaf plan per step, as HPP's StatesPathFinder) and ``rrt`` (a two-tree manipulation RRT
on the constraint graph)."""
