"""The generic compiled closed loop: a plant's dynamics kernel with a controller's step kernel.

:func:`run_closed_loop` advances any plant ``dx/dt = f(t, x, u, p)`` under zero-order hold (RK4
substeps, :func:`nanoctl.numerics.integrators.rk4_zoh_into`) with any controller step kernel of the
package-wide signature ``step(c, s, t, y, r, v, sig)`` (:mod:`nanoctl.control.protocol`), an optional
feed-forward kernel ``u_ff(x, p)`` and the actuator saturation ``u = sat(u_ff + v)``, the composable
pieces of STYLE.md Sec. 2. The measurement is the state, ``y = x``.

The disturbance enters either as an increment of the last m states after each sample (``dist_mode = 0``,
the ``d(k)`` of Eq. (1), paper 5) or as an input added to the saturated control (``dist_mode = 1``).
The loop stops at the first non-finite state or ``|x| > x_bound``, or when the controller step returns False
(its own signals diverged), and returns the completed steps.

The uncompiled reference is ``run_closed_loop(..., compiled=False)``: the same source, run by Python.
"""

from __future__ import annotations

import numpy as np

from nanoctl._jit import bind
from nanoctl.numerics.integrators import rk4_zoh_into

__all__ = ["closed_loop_for", "run_closed_loop"]

_STEP = None  # the controller step kernel; each compiled copy of the loop binds its own (closed_loop_for)


def closed_loop_for(step):
    """The compiled closed loop with the controller step kernel ``step`` bound in (one copy per step kernel).

    The loop's source is written once (:func:`_closed_loop`); each controller gets its own compiled copy
    (:func:`nanoctl._jit.bind`) in which ``step`` is a global, so numba inlines it (``@kernel(inline=True)``)
    and no reference counting of the controller's arrays is paid per call, which a kernel passed as an
    argument would cost.
    """
    return bind(_closed_loop, _STEP=step)


def run_closed_loop(dyn, dyn_into, p, step, c, s, u_ff, x0, dt, substeps, refs, dist, dist_mode, u_max, x_bound,
                    X, U, SIG, compiled=True):
    """Run :func:`_closed_loop` with ``step`` (compiled, or the same source uncompiled); returns the steps done."""
    from nanoctl._jit import pure

    loop = closed_loop_for(step)
    if not compiled:
        loop = pure(loop)
        dyn, u_ff = pure(dyn), (None if u_ff is None else pure(u_ff))
        dyn_into = None if dyn_into is None else pure(dyn_into)
    return loop(dyn, dyn_into, p, c, s, u_ff, x0, dt, substeps, refs, dist, dist_mode, u_max, x_bound, X, U, SIG)


def _closed_loop(dyn, dyn_into, p, c, s, u_ff, x0, dt, substeps, refs, dist, dist_mode, u_max, x_bound, X, U, SIG):
    """Run ``U.shape[0]`` samples; writes ``X`` (n+1, nx), ``U`` (n, m) applied control, ``SIG`` (n, k).

    ``dyn_into``: the plant's in-place form or None; ``u_ff``: a kernel ``(x, p) -> u`` or None; ``u_max``
    the bound per input, or None when the controller bounds its own output (no feed-forward then);
    ``s`` the controller state, updated in place (its final value on return). Returns the steps done.
    """
    n_steps, m = U.shape
    nx = x0.shape[0]
    x = x0.copy()
    X[0] = x
    v = np.zeros(m)
    ua = np.empty(m)
    xt = np.empty(nx)  # RK4 work buffers: nothing is allocated per step by the integrator
    dk = np.empty(nx)
    acc = np.empty(nx)
    for k in range(n_steps):
        ok = _STEP(c, s, k * dt, x, refs[k], v, SIG[k])
        if u_ff is None and u_max is None:
            for i in range(m):
                U[k, i] = v[i]
        elif u_ff is None:
            for i in range(m):
                U[k, i] = min(max(v[i], -u_max[i]), u_max[i])
        else:
            uf = u_ff(x, p)
            for i in range(m):
                U[k, i] = min(max(uf[i] + v[i], -u_max[i]), u_max[i])
        for i in range(m):
            ua[i] = U[k, i] + dist[k, i] if dist_mode == 1 else U[k, i]
        rk4_zoh_into(dyn, k * dt, x, ua, p, dt, substeps, xt, dk, acc, dyn_into)
        if dist_mode == 0:
            for i in range(m):
                x[nx - m + i] += dist[k, i]
        big = False
        for i in range(nx):
            X[k + 1, i] = x[i]
            if not np.isfinite(x[i]) or abs(x[i]) > x_bound:
                big = True
        if big or not ok:
            return k + 1
    return n_steps
