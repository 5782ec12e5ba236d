"""Re-export of :mod:`nanoctl.numerics.discretize` (ZOH lives in the numerics layer)."""

from nanoctl.numerics.discretize import zoh

__all__ = ["zoh"]
