"""Wrench estimate from measured shaft speeds (paper Fig. 7, blue path).

Shaft speed -> thrust through T = k w|w| -> body wrench through the TCM. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from ..vehicle.config import SystemConfig
from ..models.thruster_model import ThrusterModels


class WrenchEstimator:
    def __init__(self, cfg: SystemConfig):
        self.models = ThrusterModels.from_config(cfg)
        self.tcm = cfg.geometry.full

    def thrusts(self, speed: np.ndarray) -> np.ndarray:
        return self.models.thrust_from_speed(speed)

    def wrench(self, thrust: np.ndarray) -> np.ndarray:
        return self.tcm @ thrust
