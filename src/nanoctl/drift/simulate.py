"""A simulated AFM for drift experiments: sample surfaces, drift models, scans with exact sub-pixel ground truth.

The sample is a continuous height function ``S(y, x)`` [m] of sample
coordinates in pixels: a band-limited random substrate texture (periodic,
shifted exactly by Fourier phase), plus analytic features (Gaussian
nanoparticles, a hexagonal lattice with vacancies, smooth terrace steps). A scan
at drift ``d = (d_y, d_x)`` [px] is ``h(y, x) = S(y - d_y, x - d_x) + z``, so
features appear displaced by ``+d`` (the CLI sign convention) and the ground
truth is exact to machine precision, sub-pixel included. Scan-line offsets and
white noise are added per frame; between frames particles can be pushed or a
region rewritten (manipulation, Fig. 2, paper 2).

Drift models (x-y speeds 0.01 to 0.5 nm/s and z drift 0.005 nm/s, Sec. II,
paper 2): constant velocity, slowly varying velocity, and random walk. A
temperature signal correlated with the drift (thermal expansion,
``d_x = alpha (T - T_0)``) feeds the predictor's optional input.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from nanoctl.errors import InputError

__all__ = ["DriftModel", "drift_path", "Sample", "make_sample", "scan", "SimulatedSequence", "simulate_sequence",
           "shifted_sequence", "SURFACES", "DRIFT_KINDS"]

SURFACES = ("texture", "particles", "lattice", "steps")
DRIFT_KINDS = ("constant", "varying", "random_walk")


@dataclass(frozen=True, slots=True, kw_only=True)
class DriftModel:
    """Drift of the sample relative to the scanner as a function of time.

    Parameters
    ----------
    kind : {"constant", "varying", "random_walk"}
    velocity : (float, float)  [m/s]
        Mean ``(v_y, v_x)``; 0.01 to 0.5 nm/s (Sec. II, paper 2). Default (0.05, -0.2) nm/s.
    amplitude : float  [m/s]
        ``varying``: amplitude of the sinusoidal velocity change.
    period : float  [s]
        ``varying``: its period (default 4 h, the slow thermal cycle of an air-conditioned lab).
    walk_std : float  [m / sqrt(s)]
        ``random_walk``: the position increment over ``dt`` has std ``walk_std * sqrt(dt)`` per axis.
    z_velocity : float  [m/s]
        z drift, 0.005 nm/s (Sec. II, paper 2).
    alpha : float  [m/K]
        Thermal drift coefficient linking the temperature to the x drift (``T = T_0 + d_x / alpha``).
    temperature_noise : float  [K]
        White noise of the temperature sensor.
    """

    kind: str = "constant"
    velocity: tuple[float, float] = (0.05e-9, -0.2e-9)
    amplitude: float = 0.1e-9
    period: float = 4 * 3600.0
    walk_std: float = 0.02e-9
    z_velocity: float = 0.005e-9  # Sec. II, paper 2
    alpha: float = 50e-9
    temperature_noise: float = 0.002

    def __post_init__(self) -> None:
        if self.kind not in DRIFT_KINDS:
            raise InputError(f"DriftModel.kind must be one of {', '.join(DRIFT_KINDS)}, got {self.kind!r}.")
        if self.period <= 0 or self.alpha <= 0 or self.walk_std < 0 or self.temperature_noise < 0:
            raise InputError("DriftModel: period and alpha must be > 0; walk_std and temperature_noise >= 0.")


def drift_path(model: DriftModel, t: NDArray[np.float64], rng: np.random.Generator
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Drift at times ``t`` [s] (starting at 0 at ``t[0]``).

    Returns
    -------
    xy : ndarray, shape (K, 2)  [m]
        ``(d_y, d_x)``.
    z : ndarray, shape (K,)  [m]
    temperature : ndarray, shape (K,)  [K]
    """
    t = np.asarray(t, dtype=float)
    tau = t - t[0]
    v = np.asarray(model.velocity, dtype=float)
    if model.kind == "constant":
        xy = np.outer(tau, v)
    elif model.kind == "varying":
        w = 2 * np.pi / model.period
        # v(t) = v0 + A sin(w t + phase_i); integrated in closed form
        ph = np.array([0.7, 0.0])
        xy = np.outer(tau, v) + model.amplitude / w * (np.cos(ph)[None, :] - np.cos(w * tau[:, None] + ph[None, :]))
    else:
        dt = np.diff(tau, prepend=tau[0])
        inc = np.outer(dt, v) + model.walk_std * np.sqrt(dt)[:, None] * rng.standard_normal((t.size, 2))
        xy = np.cumsum(inc, axis=0)
    z = model.z_velocity * tau
    temp = 295.0 + xy[:, 1] / model.alpha + model.temperature_noise * rng.standard_normal(t.size)
    return xy, z, temp


@dataclass(frozen=True, slots=True, kw_only=True)
class Sample:
    """A simulated sample: periodic texture canvas plus analytic features (coordinates in scan pixels).

    Attributes
    ----------
    shape : (int, int)
        Scan size in pixels.
    pixel_size : (float, float)  [m]
        ``(y, x)`` pixel size.
    origin : (int, int)
        Where the scan window starts on the canvas [px].
    texture_spectrum : ndarray, complex
        FFT of the periodic texture canvas [m].
    particles : ndarray, shape (n, 4)
        ``(y, x, sigma, height)`` [px, px, px, m] in canvas coordinates.
    lattice : tuple or None
        ``(period_px, height_m, angle_rad, vacancies (m, 2) canvas px)``.
    steps : tuple or None
        ``(height_m, width_px, normal (2,), positions (m,) px)``.
    """

    shape: tuple[int, int]
    pixel_size: tuple[float, float]
    origin: tuple[int, int]
    texture_spectrum: NDArray[np.complex128]
    particles: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4)))
    lattice: tuple | None = None
    steps: tuple | None = None


def make_sample(rng: np.random.Generator, kind: str = "particles", *, shape: tuple[int, int] = (256, 256),
                pixel_size: tuple[float, float] = (1e-9, 1e-9), margin: int = 128, texture_rms: float = 0.3e-9,
                texture_corr_px: float = 2.5, n_particles: int | None = None, particle_sigma_px: float = 4.0,
                particle_height: float = 5e-9, lattice_period_px: float = 13.0, lattice_height: float = 0.5e-9,
                vacancy_fraction: float = 0.03) -> Sample:
    """A sample surface of one of :data:`SURFACES` (``texture`` is always underneath).

    The canvas is the scan plus ``margin`` px on each side (rounded to even sizes); drift beyond the
    margin wraps the texture periodically.
    """
    if kind not in SURFACES:
        raise InputError(f"make_sample: kind must be one of {', '.join(SURFACES)}, got {kind!r}.")
    R, C = shape
    Ny, Nx = R + 2 * margin, C + 2 * margin
    # band-limited texture: white noise filtered with a Gaussian of correlation length texture_corr_px
    ky = np.fft.fftfreq(Ny)[:, None]
    kx = np.fft.fftfreq(Nx)[None, :]
    Fw = np.fft.fft2(rng.standard_normal((Ny, Nx)))
    Fw *= np.exp(-2 * (np.pi * texture_corr_px) ** 2 * (ky ** 2 + kx ** 2))
    tex = np.fft.ifft2(Fw).real
    Fw *= texture_rms / max(tex.std(), 1e-300)
    parts = np.zeros((0, 4))
    lattice = None
    steps = None
    if kind == "particles":
        n = n_particles if n_particles is not None else max(8, int(R * C / 2500))
        parts = np.column_stack([rng.uniform(0, Ny, n), rng.uniform(0, Nx, n),
                                 particle_sigma_px * rng.uniform(0.7, 1.4, n),
                                 particle_height * rng.uniform(0.6, 1.4, n)])
    elif kind == "lattice":
        ang = rng.uniform(0, np.pi / 3)
        nvac = int(vacancy_fraction * Ny * Nx / (0.866 * lattice_period_px ** 2))
        vac = np.column_stack([rng.uniform(0, Ny, nvac), rng.uniform(0, Nx, nvac)])
        lattice = (lattice_period_px, lattice_height, ang, vac)
    elif kind == "steps":
        a = rng.uniform(0, np.pi)
        nrm = np.array([np.sin(a), np.cos(a)])
        pos = np.sort(rng.uniform(-0.7 * max(Ny, Nx), 0.7 * max(Ny, Nx), 6))
        steps = (1.0e-9, 3.0, nrm, pos)
    return Sample(shape=(R, C), pixel_size=tuple(pixel_size), origin=(margin, margin), texture_spectrum=Fw,
                  particles=parts, lattice=lattice, steps=steps)


def _features(sample: Sample, Y: NDArray, X: NDArray, particles: NDArray) -> NDArray[np.float64]:
    """Analytic features at canvas coordinates ``(Y, X)`` (already drift-shifted)."""
    h = np.zeros_like(Y)
    for y0, x0, s, hp in particles:
        # only a local window matters (5 sigma)
        r2 = (Y - y0) ** 2 + (X - x0) ** 2
        m = r2 < (5 * s) ** 2
        h[m] += hp * np.exp(-r2[m] / (2 * s * s))
    if sample.lattice is not None:
        a, hl, ang, vac = sample.lattice
        k = 4 * np.pi / (np.sqrt(3) * a)
        for i in range(3):
            th = ang + i * 2 * np.pi / 3
            h += hl / 3 * np.cos(k * (np.cos(th) * X + np.sin(th) * Y))
        for vy, vx in vac:
            r2 = (Y - vy) ** 2 + (X - vx) ** 2
            m = r2 < (1.2 * a) ** 2
            h[m] -= 1.5 * hl * np.exp(-r2[m] / (2 * (0.3 * a) ** 2))
    if sample.steps is not None:
        hs, w, nrm, pos = sample.steps
        proj = nrm[0] * Y + nrm[1] * X - 0.5 * (Y.shape[0] * nrm[0] + Y.shape[1] * nrm[1])
        for p in pos:
            h += hs * 0.5 * (1 + np.tanh((proj - p) / w))
    return h


def scan(sample: Sample, drift_px: tuple[float, float], *, z: float = 0.0, rng: np.random.Generator | None = None,
         noise: float = 0.02e-9, line_noise: float = 0.05e-9, particles: NDArray[np.float64] | None = None,
         rewrite: tuple[int, int, int, int, NDArray] | None = None) -> NDArray[np.float64]:
    """One scanned height image [m] of the sample displaced by ``drift_px`` = ``(d_y, d_x)`` [px].

    Parameters
    ----------
    sample : Sample
    drift_px : (float, float)  [px]
        Features appear at ``position + drift`` (exact, sub-pixel).
    z : float  [m]
        z drift (a constant offset).
    rng : numpy Generator, optional
        For white noise (std ``noise``) and per-line offsets (std ``line_noise``); None: noise-free.
    particles : ndarray, shape (n, 4), optional
        Override the sample's particles (pushed particles).
    rewrite : (r0, c0, r1, c1, patch), optional
        Replace the sample region ``[r0:r1, c0:c1]`` (scan coordinates at zero drift, so it drifts with
        the sample; placed at the nearest whole pixel) by ``patch`` [m] (a rewritten region).
    """
    R, C = sample.shape
    oy, ox = sample.origin
    F = sample.texture_spectrum
    Ny, Nx = F.shape
    dy, dx = float(drift_px[0]), float(drift_px[1])
    ky = np.fft.fftfreq(Ny)[:, None]
    kx = np.fft.fftfreq(Nx)[None, :]
    tex = np.fft.ifft2(F * np.exp(-2j * np.pi * (ky * dy + kx * dx))).real  # S(y - dy, x - dx), exact
    h = tex[oy:oy + R, ox:ox + C].copy()
    Y, X = np.meshgrid(np.arange(R, dtype=float) + oy - dy, np.arange(C, dtype=float) + ox - dx, indexing="ij")
    h += _features(sample, Y, X, sample.particles if particles is None else particles)
    h += z
    if rewrite is not None:
        r0, c0, r1, c1, patch = rewrite
        oy_, ox_ = int(round(dy)), int(round(dx))
        ys = np.arange(r0, r1) + oy_
        xs = np.arange(c0, c1) + ox_
        my = (ys >= 0) & (ys < R)
        mx = (xs >= 0) & (xs < C)
        if my.any() and mx.any():
            h[np.ix_(ys[my], xs[mx])] = patch[np.ix_(my, mx)] + z
    if rng is not None:
        h += noise * rng.standard_normal((R, C))
        h += line_noise * rng.standard_normal((R, 1))  # scan-line offsets (rows are fast-scan lines)
    return h


@dataclass(frozen=True, slots=True)
class SimulatedSequence:
    """Frames and their exact ground truth.

    Attributes
    ----------
    frames : ndarray, shape (K, rows, cols)  [m]
    t : ndarray, shape (K,)  [s]
    pixel_size : (float, float)  [m]
    drift_px : ndarray, shape (K, 2)  [px]
        ``(d_y, d_x)`` of each frame relative to frame 0.
    drift_m : ndarray, shape (K, 2)  [m]
    z : ndarray, shape (K,)  [m]
    temperature : ndarray, shape (K,)  [K]
    """

    frames: NDArray[np.float64]
    t: NDArray[np.float64]
    pixel_size: tuple[float, float]
    drift_px: NDArray[np.float64]
    drift_m: NDArray[np.float64]
    z: NDArray[np.float64]
    temperature: NDArray[np.float64]


def simulate_sequence(rng: np.random.Generator, *, n_frames: int = 10, interval_s: float = 256.0,
                      surface: str = "particles", drift: DriftModel | None = None, shape: tuple[int, int] = (256, 256),
                      pixel_size: tuple[float, float] = (1e-9, 1e-9), noise: float = 0.02e-9,
                      line_noise: float = 0.05e-9, manipulation: str = "none", jump_px: tuple[float, float] = (0, 0),
                      jump_frame: int | None = None, blank_frames: tuple[int, ...] = (),
                      margin: int = 128) -> SimulatedSequence:
    """A drifting, optionally manipulated image sequence with exact ground truth.

    Parameters
    ----------
    rng : numpy Generator
    n_frames : int
    interval_s : float  [s]
        Imaging interval (256 s, Sec. IV, paper 2).
    surface : one of :data:`SURFACES`
    drift : DriftModel, optional
    shape : (rows, cols)
    pixel_size : (float, float)  [m]
    noise, line_noise : float  [m]
    manipulation : {"none", "push", "rewrite"}
        ``push``: between frames, 2 particles inside the scan move by 6 to 12 px (Fig. 2, paper 2);
        ``rewrite``: from frame 1 on, a sample region of 1/4 x 1/4 of the image gets new content (a smooth
        random texture of 1 nm rms) every frame.
    jump_px : (float, float)  [px]
        An extra displacement added from ``jump_frame`` on (a large jump).
    blank_frames : tuple of int
        Frames replaced by noise only (tip lost).
    margin : int
        Canvas margin around the scan [px].
    """
    if manipulation not in ("none", "push", "rewrite"):
        raise InputError(f"simulate_sequence: manipulation must be none, push or rewrite, got {manipulation!r}.")
    drift = drift or DriftModel()
    sample = make_sample(rng, "particles" if manipulation == "push" and surface == "texture" else surface,
                         shape=shape, pixel_size=pixel_size, margin=margin)
    t = interval_s * np.arange(n_frames)
    xy, z, temp = drift_path(drift, t, rng)
    dpx = xy / np.asarray(pixel_size)[None, :]
    if jump_frame is not None:
        dpx[jump_frame:] += np.asarray(jump_px, dtype=float)
        xy = dpx * np.asarray(pixel_size)[None, :]
    R, C = shape
    parts = sample.particles.copy()
    frames = np.empty((n_frames, R, C))
    for k in range(n_frames):
        rewrite = None
        if manipulation == "push" and k > 0 and parts.shape[0]:
            # move two particles that are visible in the scan window (sample coordinates)
            oy, ox = sample.origin
            vis = np.nonzero((parts[:, 0] > oy + 20) & (parts[:, 0] < oy + R - 20) & (parts[:, 1] > ox + 20)
                             & (parts[:, 1] < ox + C - 20))[0]
            for i in vis[rng.permutation(vis.size)[:2]]:
                a = rng.uniform(0, 2 * np.pi)
                parts[i, :2] += rng.uniform(6, 12) * np.array([np.sin(a), np.cos(a)])
        if manipulation == "rewrite" and k > 0:
            r0, c0 = R // 2, C // 4
            from scipy.ndimage import gaussian_filter

            patch = gaussian_filter(rng.standard_normal((R // 4, C // 4)), 2.5)
            patch *= 1e-9 / max(patch.std(), 1e-300)
            rewrite = (r0, c0, r0 + R // 4, c0 + C // 4, patch)
        frames[k] = scan(sample, dpx[k], z=z[k], rng=rng, noise=noise, line_noise=line_noise, particles=parts,
                         rewrite=rewrite)
        if k in blank_frames:
            frames[k] = noise * rng.standard_normal((R, C))
    return SimulatedSequence(frames, t, tuple(pixel_size), dpx, xy, z, temp)


def shifted_sequence(img: NDArray[np.float64], rng: np.random.Generator, n: int, *, noise: float = 0.0,
                     patches: int = 0, step: float = 1.5) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A test sequence made from a real image: ``img`` moved by a random walk of exact sub-pixel shifts.

    Steps uniform in ``[-step, step]`` px per axis (frame 0 unmoved), each frame ``img`` shifted by its
    cumulative truth with an exact Fourier shift (``scipy.ndimage.fourier_shift``: circular), plus Gaussian
    noise of ``noise`` x the image's standard deviation and ``patches`` pasted blocks of 1/6 x 1/6 of the
    image copied from elsewhere (content that changes, frames 1 on). Returns ``(frames (n, H, W),
    truth (n, 2) [px, (dy, dx)])``. Unlike :func:`simulate_sequence` (our own scanner model), the texture
    here is the microscope's, so it judges the estimator on real data.
    """
    from scipy.ndimage import fourier_shift

    steps = rng.uniform(-step, step, (n, 2))
    steps[0] = 0
    truth = np.cumsum(steps, axis=0)
    F = np.fft.fft2(img)
    frames = []
    for k in range(n):
        f = np.fft.ifft2(fourier_shift(F, truth[k])).real
        if noise:
            f = f + rng.normal(0, noise * img.std(), f.shape)
        for _ in range(patches if k else 0):
            h, w = img.shape[0] // 6, img.shape[1] // 6
            r, c = rng.integers(0, img.shape[0] - h), rng.integers(0, img.shape[1] - w)
            r2, c2 = rng.integers(0, img.shape[0] - h), rng.integers(0, img.shape[1] - w)
            f[r:r + h, c:c + w] = img[r2:r2 + h, c2:c2 + w]
        frames.append(f)
    return np.array(frames), truth
