"""The cycles layer's import of the point functions, with the model as first argument (to be removed when the
cycles layer calls :func:`granfric.analysis.hopf.steady_values` and :func:`~granfric.analysis.hopf.jacobian_at`
with ``p`` alone)."""
from granfric.analysis.hopf import _jacobian_at as jacobian_at
from granfric.analysis.hopf import _steady_values as steady_values

__all__ = ["jacobian_at", "steady_values"]
