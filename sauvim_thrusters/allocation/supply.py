"""Supply compensation for ESC thrusters: which supply voltage the allocator's models use.

An ESC thruster's thrust at a given input moves by 60-80 % between a 10 V and a 20 V supply,
so the allocator converts thrust to input (and bounds the thrust) at the battery's present
voltage, read from ``battery_state``. ``SupplyTracker`` decides which voltage that is: the
last plausible reading while it is fresh, otherwise the thrusters' nominal
``supply_voltage``; with compensation off, always the nominal one. Pure Python, no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..vehicle.config import SupplyConfig
from ..models.esc_model import SUPPLY_MARGIN, EscCurve

NOMINAL, MEASURED, STALE = 'nominal', 'measured', 'stale'
# Readings closer than this to the supply in use do not move it (each move re-derives the
# ESC tables and the allocator's bounds): the supply in use is within 0.02 V of the last
# reading, which moves a T200's thrust by at most 0.19 % of its max thrust (13-16.8 V,
# any input: benchmarks/bench_supply.py), well inside the model's 1-2 %.
SUPPLY_RESOLUTION = 0.02  # V
# A supply that moves is snapped to this grid (within 0.01 V of the reading: the supply in
# use stays within SUPPLY_RESOLUTION of it), so that a battery coming back to a voltage
# finds the ESC tables of it derived already (thruster_model.TABLE_CACHE).
SUPPLY_STEP = 0.02  # V


def snapped(voltage: float) -> float:
    """The supply on the SUPPLY_STEP grid nearest a reading (the same float for the same
    grid point, whatever the reading)."""
    return round(voltage / SUPPLY_STEP) / round(1.0 / SUPPLY_STEP)


def plausible_range(cfg: SupplyConfig, curves) -> tuple[float, float]:
    """(lowest, highest) accepted battery voltage: the configured bounds, or where they are
    0 the span every ESC model covers (its measured supplies +/- SUPPLY_MARGIN)."""
    esc = [c for c in curves if isinstance(c, EscCurve)]
    lo = max((c.supply_range[0] - SUPPLY_MARGIN for c in esc), default=0.0)
    hi = min((c.supply_range[1] + SUPPLY_MARGIN for c in esc), default=math.inf)
    return (cfg.min_voltage or max(lo, 0.0), cfg.max_voltage or hi)


@dataclass
class SupplyTracker:
    """The supply the ESC models are evaluated at: ``supply`` is the last plausible reading
    while it is fresh and compensation is on, else None (each thruster's nominal
    supply_voltage). ``reading`` and ``check`` say whether ``supply`` changed, so the caller
    re-derives its tables only then."""

    cfg: SupplyConfig
    low: float
    high: float
    voltage: float = math.nan  # last accepted reading, V
    stamp: float = -math.inf  # steady-clock s of it
    readings: int = 0
    stale_events: int = 0
    state: str = NOMINAL
    applied: float = math.nan  # the measured supply in use (within SUPPLY_RESOLUTION)

    @property
    def supply(self) -> float | None:
        return self.applied if self.state == MEASURED else None

    def validate(self, voltage) -> str | None:
        """Why a battery_state voltage is rejected, or None."""
        if not isinstance(voltage, float) or not math.isfinite(voltage):
            return f'voltage is {voltage!r}, not a finite number'
        if not self.low <= voltage <= self.high:
            return (f'voltage {voltage:g} V is outside the plausible {self.low:g}-'
                    f'{self.high:g} V (supply.min_voltage, supply.max_voltage)')
        return None

    def reading(self, voltage: float, now: float) -> bool:
        """A validated reading at steady-clock time ``now`` (s)."""
        before = self.supply
        self.voltage, self.stamp = voltage, now
        self.readings += 1
        if self.cfg.compensation:
            self.state = MEASURED
            if not abs(voltage - self.applied) < SUPPLY_RESOLUTION:  # also the first (NaN)
                self.applied = snapped(voltage)
        return self.supply != before

    def check(self, now: float) -> bool:
        """Called periodically: back to the nominal supply when the reading goes stale."""
        if self.state == MEASURED and now - self.stamp > self.cfg.stale_timeout:
            self.state = STALE
            self.stale_events += 1
            return True
        return False

    def reconfigure(self, cfg: SupplyConfig, low: float, high: float) -> None:
        """New supply.* parameters; the last reading and the counts stay."""
        self.cfg, self.low, self.high = cfg, low, high
        if not cfg.compensation:
            self.state = NOMINAL
        elif self.state == NOMINAL and self.readings:
            self.state, self.applied = MEASURED, snapped(self.voltage)  # check(): fresh?

    def report(self, using: str, in_use) -> tuple[bool, str, dict]:
        """A node's supply status: (fresh, message, values). ``using`` names what a fresh
        reading is used for ('compensating at'), ``in_use`` the supplies in force per thruster
        (NaN for a thruster without an ESC)."""
        if self.supply is not None:
            fresh, message = True, f'{using} {self.voltage:.3g} V'
        elif self.readings:
            fresh, message = False, 'battery_state stale: nominal supply_voltage'
        else:
            fresh, message = False, 'no battery_state yet: nominal supply_voltage'
        return fresh, message, {
            'state': self.state,
            'supply_in_use_V': ', '.join(f'{v:.4g}' for v in in_use if math.isfinite(v)),
            'last_reading_V': f'{self.voltage:.4g}', 'readings': self.readings,
            'stale_events': self.stale_events, 'plausible_range_V': f'{self.low:g}..{self.high:g}'}
