"""Baseline allocators for comparison: the pseudo-inverse clipped or scaled into the
bounds, as the thruster managers people use today saturate. ``benchmarks/bench_allocation.py``
and the tests hold the constrained allocator (``allocation``) against them.

Pure numpy; no rclpy.
"""

from __future__ import annotations

import numpy as np

from .allocator import CLOSED_FORM, AllocationResult, evaluate, screen, thrust_bounds
from ..vehicle.config import SystemConfig
from ..vehicle.geometry import RANK_TOLERANCE


class PseudoInverseScalingAllocator:
    """T = A# B over the available thrusters, scaled down uniformly into the bounds.

    The way CentraleNantes thruster_manager saturates; kept as a baseline. A failed
    (capacity 0) thruster is left out of the pseudo-inverse, which is the most these
    managers do on a failure. Written as lean as the constrained allocator's hot path,
    so the benchmark compares like with like.
    """

    def __init__(self, cfg: SystemConfig, capacity: np.ndarray | None = None):
        self.full = np.ascontiguousarray(cfg.geometry.full)
        self.controlled = cfg.geometry.axis_index
        self.lower, self.upper = thrust_bounds(cfg, capacity)
        self.weights = np.asarray(cfg.axis_weights, dtype=float)[self.controlled]
        # as screen and evaluate take them
        self._bounds = self.lower.tolist(), self.upper.tolist()
        self._weight_list = self.weights.tolist()
        self._evaluated_axes = (None if np.array_equal(self.controlled, np.arange(6))
                                else self.controlled)
        active = self.upper > self.lower
        self.pinv = np.zeros((cfg.geometry.n_thrusters, len(cfg.controlled_axes)))
        self.pinv[active] = np.linalg.pinv(cfg.geometry.matrix[:, active],
                                           rcond=RANK_TOLERANCE)
        # Fraction of its bound a thrust uses: max(t / upper, t / lower).
        with np.errstate(divide='ignore'):
            self.inverse_upper = np.where(self.upper > 0, 1.0 / self.upper, 0.0)
            self.inverse_lower = np.where(self.lower < 0, 1.0 / self.lower, 0.0)

    def _result(self, t: np.ndarray, b: np.ndarray, saturated: bool) -> AllocationResult:
        achieved, shortfall, _, weighted = evaluate(self.full, t, self.lower, self.upper, b,
                                                    self._evaluated_axes, self._weight_list,
                                                    0.0)
        return AllocationResult(t, achieved, saturated, shortfall, weighted, CLOSED_FORM)

    def allocate(self, wrench6: np.ndarray) -> AllocationResult:
        b = np.asarray(wrench6, dtype=float)[self.controlled]
        t = self.pinv @ b
        peak = np.maximum(t * self.inverse_upper, t * self.inverse_lower).max()
        if peak > 1.0:
            t /= peak
        return self._result(t, b, peak > 1.0)


class PseudoInverseClipAllocator(PseudoInverseScalingAllocator):
    """T = clip(A# B): what uuv_simulator and Plankton do; kept as a baseline."""

    def allocate(self, wrench6: np.ndarray) -> AllocationResult:
        b = np.asarray(wrench6, dtype=float)[self.controlled]
        t, overshoot, _ = screen(self.pinv, b, *self._bounds, self.lower.size)
        return self._result(t, b, overshoot > 0.0)  # _result clips
