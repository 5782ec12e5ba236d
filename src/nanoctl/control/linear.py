"""Linear controllers: LQR gains (python-control), PD gains and their compiled step kernels.

``lqr_gain`` wraps ``control.dlqr`` (python-control) for ``x(k+1) = Ad x + Bd u``
with ``(Ad, Bd)`` from :func:`nanoctl.numerics.discretize.zoh`; the control
``u = u_ff - K x`` is saturated by the caller's :class:`~nanoctl.sim.Saturation`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel
from nanoctl.numerics.discretize import zoh
from nanoctl.numerics.small import matvec_into

__all__ = ["lqr_gain", "pd_gain", "LinearFeedbackParams", "LTIParams", "linear_feedback_step", "lti_step"]


def lqr_gain(A: NDArray[np.float64], B: NDArray[np.float64], dt: float, Qx: NDArray[np.float64],
             R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Discrete LQR gain ``K`` (u = -K x) for the ZOH discretisation of ``(A, B)`` at ``dt``."""
    import control

    Ad, Bd = zoh(A, B, dt)
    K, _, _ = control.dlqr(Ad, Bd, np.atleast_2d(Qx), np.atleast_2d(R))
    return np.asarray(K)


def pd_gain(kp: NDArray[np.float64] | float, kd: NDArray[np.float64] | float, m: int) -> NDArray[np.float64]:
    """``K = [diag(kp), diag(kd)]`` so that ``u = -K [q; q'] = -kp q - kd q'``."""
    return np.hstack([np.diag(np.broadcast_to(np.asarray(kp, float), (m,))),
                      np.diag(np.broadcast_to(np.asarray(kd, float), (m,)))])


# ---------------------------------------------------------------- compiled step kernels
# Every compiled controller step of the package has one signature (see nanoctl.control.protocol):
#     step(c, s, t, y, r, v, sig)
# c: the controller's frozen parameters (a NamedTuple read by name in compiled code); s: its state, a float
# array updated in place; t [s]; y the measurement; r the reference row; v the control written in place
# (before the simulator's feed-forward and saturation); sig the diagnostic signals row written in place.
# It returns False when its own signals left their bounds (the simulator then stops after that sample).


class LinearFeedbackParams(NamedTuple):
    """Parameters of :func:`linear_feedback_step`: ``v = -K (y - r)`` with the first m positions wrapped."""

    K: NDArray[np.float64]  # (m, n) gain
    wrap: bool  # wrap the position errors (the first m components) to [-pi, pi)


class LTIParams(NamedTuple):
    """A discrete linear system ``xc+ = A xc + B e``, ``v = C xc + D e`` (:func:`lti_step`)."""

    A: NDArray[np.float64]  # (nc, nc)
    B: NDArray[np.float64]  # (nc, ny)
    C: NDArray[np.float64]  # (m, nc)
    D: NDArray[np.float64]  # (m, ny)


@kernel(inline=True)
def linear_feedback_step(c, s, t, y, r, v, sig):
    """``v = -K e`` with ``e = y - r``, the first m (position) errors wrapped when ``c.wrap``.

    With the feed-forward ``u_ref(x)`` and the saturation of the simulator this is the baseline
    ``u = sat(u_ref(x) - K e)`` of the paper-5 experiments (LQR, PD plus gravity, zero control).
    """
    n = y.shape[0]
    m = v.shape[0]
    e = np.empty(n)
    for i in range(n):
        e[i] = y[i] - r[i]
    if c.wrap:
        for i in range(m):
            e[i] = (e[i] + np.pi) % (2 * np.pi) - np.pi
    matvec_into(c.K, e, v)
    for i in range(m):
        v[i] = -v[i]
    return True


@kernel(inline=True)
def _affine_into(M, a, N, b, out):
    """``out = M a + N b``, each row summed in order (a controller's output or state update)."""
    for i in range(out.shape[0]):
        acc = 0.0
        for j in range(a.shape[0]):
            acc += M[i, j] * a[j]
        for j in range(b.shape[0]):
            acc += N[i, j] * b[j]
        out[i] = acc


@kernel(inline=True)
def lti_step(c, s, t, y, r, v, sig):
    """A discrete state-space controller on ``e = y - r``: ``v = C s + D e``, then ``s <- A s + B e``."""
    e = np.empty(y.shape[0])
    for i in range(y.shape[0]):
        e[i] = y[i] - r[i]
    _affine_into(c.C, s, c.D, e, v)
    s_new = np.empty(s.shape[0])
    _affine_into(c.A, s, c.B, e, s_new)
    for i in range(s.shape[0]):
        s[i] = s_new[i]
    return True
