import numpy as np
import pinocchio as pin

from manipulation.planning.timing import Limits, parameterize


def test_limits_rest_and_path_are_kept(box_table) -> None:
    scene = box_table
    model, r = scene.model, scene.robot_slice()
    q0 = scene.q_init
    q1, q2 = q0.copy(), q0.copy()
    q1[:6] += [0.8, -0.3, 0.2, 0.0, 0.5, 0.1]
    q2[:6] = q1[:6] + [0.001, 0.4, 0.0, -0.2, 0.0, 0.0]
    limits = Limits(np.full(6, 1.0), np.full(6, 2.0))
    qs, ts = parameterize(model, np.array([q0, q1, q2]), r, limits)
    assert ts[0] == 0 and np.all(np.diff(ts) > 0)
    v = np.diff(qs[:, r], axis=0) / np.diff(ts)[:, None]
    assert np.max(np.abs(v)) <= 1.0 + 1e-6
    # starts and ends at rest: the first and last pieces are slower than the fastest
    assert np.max(np.abs(v[0])) < 0.5 and np.max(np.abs(v[-1])) < 0.5
    # every added waypoint lies on one of the two straight pieces
    for q in qs:
        on = [abs(np.linalg.norm(q[r] - a[r]) + np.linalg.norm(b[r] - q[r]) - np.linalg.norm(b[r] - a[r])) < 1e-9
              for a, b in ((q0, q1), (q1, q2))]
        assert any(on)
    # the slowest possible: the time is at least what the velocity limit alone allows
    assert ts[-1] >= np.max(np.abs(q1[r] - q0[r])) + np.max(np.abs(q2[r] - q1[r]))
