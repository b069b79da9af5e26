"""Thrust allocation: body wrench -> per-thruster thrusts within bounds.

Pure numpy. ``make_allocator`` returns the allocator the node uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SystemConfig


@dataclass
class AllocationResult:
    thrust: np.ndarray  # (n,) N
    achieved: np.ndarray  # (6,) full A T of the thrusts, N and N m
    saturated: bool  # the commanded wrench could not be met on the controlled axes


def thrust_bounds(cfg: SystemConfig, capacity: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Lower (reverse, negative) and upper (forward) thrust bounds scaled by capacity."""
    cap = cfg.column('capacity') if capacity is None else np.asarray(capacity, dtype=float)
    return -cfg.column('max_reverse_thrust') * cap, cfg.column('max_forward_thrust') * cap


class PseudoInverseScalingAllocator:
    """T = A# B, scaled down uniformly until every thruster is within its bounds.

    The way CentraleNantes thruster_manager saturates; kept as a baseline.
    """

    def __init__(self, cfg: SystemConfig, capacity: np.ndarray | None = None):
        self.geometry = cfg.geometry
        self.lower, self.upper = thrust_bounds(cfg, capacity)

    def allocate(self, wrench6: np.ndarray) -> AllocationResult:
        t = self.geometry.particular_solution(wrench6)
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = np.where(t > 0, self.upper / t, np.where(t < 0, self.lower / t, np.inf))
        scale = min(1.0, float(np.min(ratio))) if t.size else 1.0
        t = np.clip(t * max(scale, 0.0), self.lower, self.upper)
        return AllocationResult(t, self.geometry.wrench(t), scale < 1.0)


class PseudoInverseClipAllocator(PseudoInverseScalingAllocator):
    """T = clip(A# B): what uuv_simulator and Plankton do; kept as a baseline."""

    def allocate(self, wrench6: np.ndarray) -> AllocationResult:
        t0 = self.geometry.particular_solution(wrench6)
        t = np.clip(t0, self.lower, self.upper)
        return AllocationResult(t, self.geometry.wrench(t), bool(np.any(t != t0)))


def make_allocator(cfg: SystemConfig, capacity: np.ndarray | None = None):
    return PseudoInverseScalingAllocator(cfg, capacity)
