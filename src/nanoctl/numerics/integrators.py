"""Fixed-step integrators for continuous-time plants ``dx/dt = f(t, x, u, p)``.

Kernels (numba-compiled, see :mod:`nanoctl._jit`). ``f`` is itself a kernel
with the package-wide signature ``dynamics(t, x, u, p) -> dx/dt``; the ``*_into``
forms advance the state in place with a reused work buffer and optionally take
the plant's in-place form ``f_into(t, x, u, p, dx)`` as well
(:func:`nanoctl.plants.base.in_place_form`), so that a compiled loop allocates nothing per step.

Symbols: ``t`` time [s], ``dt`` step [s], ``x`` state, ``u`` input held over
the step (zero-order hold), ``p`` the plant's kernel parameters (a vector or a record read by name).
"""

from __future__ import annotations

import numpy as np

from nanoctl._jit import bind, kernel

__all__ = ["rk4_step", "rk4_step_into", "rk4_zoh", "rk4_zoh_into", "rk4_zoh_of"]

_F = None  # the dynamics kernel of a bound copy of _rk4_zoh_bound (rk4_zoh_of)


@kernel(inline=True)
def _derivative_into(f, f_into, t, x, u, p, dk):
    """``dk = f(t, x, u, p)``, written in place by the plant's in-place form ``f_into`` when there is one."""
    if f_into is None:
        dk[:] = f(t, x, u, p)
    else:
        f_into(t, x, u, p, dk)


@kernel(numpy_errors=True)
def rk4_step_into(f, t, x, u, p, dt, xt, dk, acc, f_into=None):
    """One classical Runge-Kutta step of order 4 with ``u`` held constant, advancing ``x`` in place.

    ``xt``, ``dk``, ``acc`` (each of the length of ``x``) are work buffers reused across steps: the
    stage state, the stage derivative and the weighted sum of the stage derivatives. ``f_into(t, x, u,
    p, dx)``, optional, is the in-place form of ``f`` (the same equations written into ``dx``); with it the
    step allocates nothing, without it each stage is the array ``f`` returns.

    Notes
    -----
    k1 = f(t, x), k2 = f(t + dt/2, x + dt/2 k1), k3 = f(t + dt/2, x + dt/2 k2),
    k4 = f(t + dt, x + dt k3), x+ = x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
    (Butcher 2008, Numerical Methods for ODEs, Sec. 32). The sum is accumulated stage by stage in the
    order written, ((k1 + 2 k2) + 2 k3) + k4, so the result is the same to the last bit.
    """
    n = x.shape[0]
    h = 0.5 * dt
    _derivative_into(f, f_into, t, x, u, p, dk)
    for i in range(n):
        acc[i] = dk[i]
        xt[i] = x[i] + h * dk[i]
    _derivative_into(f, f_into, t + h, xt, u, p, dk)
    for i in range(n):
        acc[i] = acc[i] + 2.0 * dk[i]
        xt[i] = x[i] + h * dk[i]
    _derivative_into(f, f_into, t + h, xt, u, p, dk)
    for i in range(n):
        acc[i] = acc[i] + 2.0 * dk[i]
        xt[i] = x[i] + dt * dk[i]
    _derivative_into(f, f_into, t + dt, xt, u, p, dk)
    c = dt / 6.0
    for i in range(n):
        x[i] = x[i] + c * (acc[i] + dk[i])


@kernel
def rk4_step(f, t, x, u, p, dt):
    """One classical Runge-Kutta step of order 4 with ``u`` held constant; returns the new state.

    Allocating form of :func:`rk4_step_into` (``x`` is not modified).
    """
    out = x.astype(np.float64)  # a float copy
    n = x.shape[0]
    rk4_step_into(f, t, out, u, p, dt, np.empty(n), np.empty(n), np.empty(n))
    return out


@kernel(inline=True)
def rk4_zoh_into(f, t, x, u, p, dt, substeps, xt, dk, acc, f_into=None):
    """:func:`rk4_zoh` advancing ``x`` in place; work buffers and ``f_into`` as in :func:`rk4_step_into`."""
    h = dt / substeps
    for i in range(substeps):
        rk4_step_into(f, t + i * h, x, u, p, h, xt, dk, acc, f_into)


@kernel
def rk4_zoh(f, t, x, u, p, dt, substeps):
    """Advance one sample period ``dt`` under zero-order hold with ``substeps`` RK4 steps.

    This is the zero-order-hold discretisation the papers use for their
    discrete-time designs (paper 5, Sec. V: "discretized with standard
    zero-order-hold technique"): ``x(k+1) = Phi_dt(x(k), u(k))`` with the input
    held over the period, integrated to RK4 accuracy. Returns the new state (``x`` is not modified).
    """
    y = x.astype(np.float64)  # a float copy
    n = x.shape[0]
    rk4_zoh_into(f, t, y, u, p, dt, substeps, np.empty(n), np.empty(n), np.empty(n))
    return y


def _rk4_zoh_bound(t, x, u, p, dt, substeps):
    """:func:`rk4_zoh` of the bound dynamics ``_F``: ``substeps`` classical RK4 steps, ``u`` held.

    Notes
    -----
    The stages as in :func:`rk4_step_into` (Butcher 2008, Sec. 32): k1 = f(t, y), k2 = f(t + h/2, y + h/2 k1),
    k3 = f(t + h/2, y + h/2 k2), k4 = f(t + h, y + h k3), y+ = y + h/6 (((k1 + 2 k2) + 2 k3) + k4),
    the same operations in the same order, so the result is the same to the last bit.
    """
    h = dt / substeps
    y = x.copy()
    for i in range(substeps):
        ti = t + i * h
        k1 = _F(ti, y, u, p)
        k2 = _F(ti + 0.5 * h, y + 0.5 * h * k1, u, p)
        k3 = _F(ti + 0.5 * h, y + 0.5 * h * k2, u, p)
        k4 = _F(ti + h, y + h * k3, u, p)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return y


def rk4_zoh_of(f):
    """``rk4_zoh`` with the dynamics kernel ``f`` bound in: ``step(t, x, u, p, dt, substeps) -> x_next``.

    For a kernel that integrates a plant inside itself (the pick-up and pushing plant steps): numba cannot
    cache a kernel that passes another kernel as a value, so the integrator is bound to the dynamics
    (:func:`nanoctl._jit.bind`) and called by name.
    """
    return bind(_rk4_zoh_bound, _F=f)
