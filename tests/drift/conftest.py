"""Fixtures of the drift tests: the real AFM files of ``../shared/data/afm`` (skipped where absent)."""

from pathlib import Path

import pytest

_REPO = Path(__file__).resolve().parents[2]


def afm_data_dir() -> Path | None:
    """``<repo>/../shared/data/afm`` (the CI layout) or ``/work/shared/data/afm``; None when neither exists."""
    for d in (_REPO.parent / "shared" / "data" / "afm", Path("/work/shared/data/afm")):
        if d.is_dir():
            return d
    return None


@pytest.fixture(scope="session")
def afm_dir() -> Path:
    d = afm_data_dir()
    if d is None:
        pytest.skip("real AFM data (../shared/data/afm) not present")
    return d
