"""Planning inside one leaf of a transition's foliation: the reduced (explicit) leaf,
OMPL's and the built-in RRTConnect on it, the closed-chain planner for implicit leaves,
and shortcuts that stay in the leaf."""
