"""``print(traj)``: one short line (steps, span, signals with units and shapes, status), never the arrays."""

import numpy as np

from nanoctl.sim.trajectory import Trajectory


def test_repr_is_one_short_line():
    n = 100_000
    tr = Trajectory(t=np.arange(n) * 0.01, signals={"theta": np.zeros(n), "F": np.ones((n, 1))},
                    units={"theta": "rad", "F": "N m"}, seed=3)
    r = repr(tr)
    assert r == ("Trajectory(100000 steps, t = 0..1000 s; theta [rad] (100000,), F [N m] (100000, 1); "
                 "status='ok', seed=3)")  # 0.01 s * 99999 = 999.99 s, shown to 4 significant digits
    assert str(tr) == r and "\n" not in r
