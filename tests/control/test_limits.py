from __future__ import annotations

import numpy as np

from manipulation.control import JointLimits

from .conftest import state_at


def test_bounds_keep_one_step_inside_the_limits(ur3):
    limits = JointLimits.from_model(ur3.model, 6, period=0.002)
    q = ur3.q_init.copy()
    q[1] = -1e-4  # 0.1 mrad below the upper limit 0 of the shoulder lift
    lo, hi = limits.bounds(state_at(ur3, q))
    assert hi[1] <= (0.0 - q[1]) / 0.002 + 1e-12 and hi[1] > 0
    assert lo[1] == -limits.velocity[1]
    q[1] = 0.01  # already past it: only moving back is allowed
    lo, hi = limits.bounds(state_at(ur3, q))
    assert hi[1] < 0 and lo[1] <= hi[1]


def test_unbounded_velocities_get_the_default(panda):
    limits = JointLimits.from_model(panda.model, 7, period=0.002, default_velocity=1.5)
    assert np.all(np.isfinite(limits.velocity)) and limits.velocity[0] == 2.175
    assert limits.describe()["lower"][0] is not None
    assert limits.describe()["joints"][0] == "panda/panda_joint1"
