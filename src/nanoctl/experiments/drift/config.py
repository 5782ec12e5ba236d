"""Configuration of the ``drift`` experiment (paper 2): the pydantic ``Config``, ``QUICK``, the paper's figures and
the names of the scenarios, texture images and methods.

One job: the validated settings. Where a value comes from is said at the field; departures carry a
``# Deviation:`` comment.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from nanoctl.config import StrictModel

NAME = "drift"

PAPER_MEAN_NM = 1.62  # Sec. IV, paper 2
PAPER_PEAK_NM = 6.88  # Sec. IV, paper 2
PAPER_SECONDS_PER_FRAME = 15.0  # Sec. IV, paper 2 (Pentium M 1.86 GHz)
SCENARIOS = ("none", "pushed", "rewritten", "lattice", "large_jump")
TEXTURE_IMAGES = {  # real images for sequences of exact shifts: name -> (file under the data folder, frame)
    "spm_polymer": ("playnano-0.1.0/spm_folder_0/000.102", 0),
    "sxm_si7x7": ("ethz-micro_matlab_nanonis/Si_7x7_028.sxm", 0),
    "asd_dna": ("afmreader-0.0.7/extra_sample.asd", 20),
    "asd_lattice": ("playnano-0.1.0/asd_sample_0.asd", 5),
}
TEXTURE_CASES = ("pure_shift", "noise_and_patches")
METHODS = ("ours", "paper", "skimage", "opencv")


class EstimationCfg(StrictModel):
    """Simulated sequences for the accuracy table."""

    image_px: int = Field(512, ge=64, le=8192)  # 512 x 512 px frames, Sec. IV, paper 2
    pixel_nm: float = Field(1000.0 / 512, gt=0)  # 1 um^2 in 512 px, Sec. IV, paper 2
    n_frames: int = Field(8, ge=3, le=100000)
    interval_s: float = Field(256.0, gt=0)  # Sec. IV, paper 2
    velocity_nm_s: tuple[float, float] = (0.05, -0.1)  # (y, x), within 0.01-0.5 nm/s, Sec. II, paper 2
    jump_px: tuple[float, float] = (-30.0, 100.0)  # large jump (beyond the +-64 px of Sec. III.B)
    noise_nm: float = Field(0.02, ge=0)
    line_noise_nm: float = Field(0.05, ge=0)
    scenarios: list[Literal[SCENARIOS]] = Field(default_factory=lambda: list(SCENARIOS))  # simulated scenarios to run


class RealCfg(StrictModel):
    """Real files (skipped when absent)."""

    enabled: bool = True
    data_dir: str = ""  # empty: $NANOCTL_AFM_DATA or ../shared/data/afm next to the repository
    max_frames: int = Field(64, ge=2, le=100000)
    closure_k: int = Field(5, ge=2, le=100000)
    texture_frames: int = Field(12, ge=3, le=1000)  # real-image-derived sequences: frames of exact Fourier shifts
    texture_images: list[Literal[tuple(TEXTURE_IMAGES)]] = Field(default_factory=lambda: list(TEXTURE_IMAGES))


class PredictionCfg(StrictModel):
    """The 8-hour prediction experiment (Sec. IV, paper 2)."""

    hours: float = Field(8.0, gt=0)  # Sec. IV, paper 2
    interval_s: float = Field(256.0, gt=0)  # Sec. IV, paper 2
    image_px: int = Field(256, ge=64, le=8192)
    pixel_nm: float = Field(1000.0 / 512, gt=0)
    velocity_nm_s: tuple[float, float] = (0.03, 0.1)  # (y, x) mean velocity, within the paper's range
    amplitude_nm_s: float = Field(0.05, ge=0)  # slow velocity change (4 h period; our choice)
    period_s: float = Field(4 * 3600.0, gt=0)
    nn_max_nfev: int = Field(50, ge=2, le=100000)
    nn_max_nfev_online: int = Field(3, ge=1, le=100000)


class Config(StrictModel):
    """The ``drift`` experiment."""

    estimation: EstimationCfg = EstimationCfg()
    real: RealCfg = RealCfg()
    prediction: PredictionCfg = PredictionCfg()


QUICK = {
    "estimation.image_px": 192,
    "estimation.n_frames": 3,
    "estimation.jump_px": [-20.0, 70.0],
    "real.max_frames": 4,
    "real.texture_frames": 5,
    "real.texture_images": ["asd_dna"],
    "prediction.hours": 2.0,
    "prediction.image_px": 128,
    "prediction.nn_max_nfev": 6,
    "prediction.nn_max_nfev_online": 1,
}
