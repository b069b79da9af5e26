"""Simulated ESC-driven thruster (T200 class): ESC, brushless motor, propeller, eRPM telemetry.

Physics (docs/esc_plant.md), per thruster, u the normalised input (+-10 V = full throttle):
    d     = duty(|u|, V_s)           0 inside the dead band; past it, a table over throttle,
                                     linear in the supply V_s between the identified supplies
    V_m   = sgn(u) d V_s             open-loop ESC: motor voltage = duty x supply
    i_m   = (V_m - k_e w) / R        DC model of the brushless motor, R winding + ESC switches
    J dw/dt = k_e i_m - Q(w)         Q = q2 w^2 + q3 |w|^3 (signed), propeller load torque
    T     = c2 w^2 + c3 |w|^3        signed, forward and reverse coefficients (T/w^2 rises
                                     with speed, as the T200's does)
    i_s   = |V_m| i_m sgn(u) / V_s + i_0   supply current (power balance) plus the ESC's own
Inside the dead band the ESC does not drive: the motor coasts (i_m = 0) unless braking, when
the windings are shorted (V_m = 0). The ESC reports the shaft speed as its telemetry does:
the mean speed over each telemetry period (from commutation timing), in eRPM quantised to
``erpm_resolution``, read at ``telemetry_rate``.

The arrays here are per ESC thruster: duty, torque, thrust, telemetry and the steady state
(identification, virtual_rig, checks). simulation.ThrusterSimulation steps the same physics
(linearly implicit Euler) in a plain loop. Pure numpy.
"""

from __future__ import annotations

import numpy as np

from ..models import VOLTAGE_LIMIT
from ..vehicle.thruster_config import EscPlantConfig

RPM_PER_RAD_S = 60.0 / (2.0 * np.pi)


class EscPlants:
    """The parameters of several ESC plants as arrays, and their physics (module doc)."""

    def __init__(self, plants: tuple[EscPlantConfig, ...]):
        self.plants = tuple(plants)

        def col(attr, k=None):
            return np.array([getattr(p, attr) if k is None else getattr(p, attr)[k]
                             for p in plants], dtype=float)
        self.ke = col('back_emf_constant')
        self.resistance = col('winding_resistance')
        self.idle_current = col('idle_current')
        self.deadband_fwd = col('forward_deadband')
        self.deadband_rev = col('reverse_deadband')
        self.q2_fwd, self.q3_fwd = col('forward_load_torque', 0), col('forward_load_torque', 1)
        self.q2_rev, self.q3_rev = col('reverse_load_torque', 0), col('reverse_load_torque', 1)
        self.c2_fwd, self.c3_fwd = col('forward_thrust_curve', 0), col('forward_thrust_curve', 1)
        self.c2_rev, self.c3_rev = col('reverse_thrust_curve', 0), col('reverse_thrust_curve', 1)
        self.inertia = col('rotor_inertia')
        self.pole_pairs = col('pole_pairs')
        self.telemetry_rate = col('telemetry_rate')
        self.erpm_resolution = col('erpm_resolution')
        # duty tables, grouped: plants with the same tables are evaluated together
        groups: dict = {}
        for k, p in enumerate(plants):
            rows = len(p.duty_supplies)
            key = (p.duty_supplies, p.forward_duty, p.reverse_duty)
            if key not in groups:
                groups[key] = ([], np.array(p.duty_supplies),
                               np.array(p.forward_duty).reshape(rows, -1),
                               np.array(p.reverse_duty).reshape(rows, -1))
            groups[key][0].append(k)
        self._groups = [(np.array(idx), supplies, fwd, rev, np.linspace(0.0, 1.0, fwd.shape[1]))
                        for idx, supplies, fwd, rev in groups.values()]

    @property
    def n(self) -> int:
        return len(self.plants)

    def duty(self, u: np.ndarray, supply: np.ndarray) -> np.ndarray:
        """ESC duty (0..1) for inputs ``u`` (V, clamped to +-10) at supplies ``supply`` (V)."""
        return self.blend(self.row_duties(u), supply)

    def row_duties(self, u: np.ndarray) -> list[np.ndarray]:
        """The duty of every table row for inputs ``u``, per group of plants: the part of
        ``duty`` that does not depend on the supply (the simulation keeps it per command)."""
        u = np.minimum(np.maximum(np.nan_to_num(np.asarray(u, dtype=float)), -VOLTAGE_LIMIT),
                       VOLTAGE_LIMIT)
        fwd = u > 0.0
        band = np.where(fwd, self.deadband_fwd, self.deadband_rev)
        a = np.abs(u)
        throttle = np.minimum(np.maximum((a - band) / (VOLTAGE_LIMIT - band), 0.0), 1.0)
        inside = a <= band
        out = []
        for idx, _, f_rows, r_rows, knots in self._groups:
            t, f = throttle[idx], fwd[idx]
            rows = np.array([np.where(f, np.interp(t, knots, fr), np.interp(t, knots, rr))
                             for fr, rr in zip(f_rows, r_rows)])
            rows[:, inside[idx]] = 0.0
            out.append(rows)
        return out

    def blend(self, row_duties: list[np.ndarray], supply) -> np.ndarray:
        """Duty from ``row_duties``: linear in the supply between the rows, held outside."""
        supply = np.broadcast_to(np.asarray(supply, dtype=float), (self.n,))
        duty = np.empty(self.n)
        for (idx, supplies, _, _, _), rows in zip(self._groups, row_duties):
            if len(supplies) == 1:
                duty[idx] = rows[0]
                continue
            v = supply[idx]
            k = np.minimum(np.maximum(np.searchsorted(supplies, v) - 1, 0), len(supplies) - 2)
            lo, hi = supplies[k], supplies[k + 1]
            frac = np.minimum(np.maximum((v - lo) / (hi - lo), 0.0), 1.0)
            cols = np.arange(len(idx))
            duty[idx] = rows[k, cols] * (1.0 - frac) + rows[k + 1, cols] * frac
        return duty

    def load_torque(self, w: np.ndarray, scale: float | np.ndarray = 1.0
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Propeller torque Q(w) (N m, signed as w) times ``scale``, and its slope dQ/dw."""
        a = np.abs(w)
        fwd = w >= 0.0
        q2 = np.where(fwd, self.q2_fwd, self.q2_rev) * scale
        q3 = np.where(fwd, self.q3_fwd, self.q3_rev) * scale
        return np.sign(w) * (q2 * a * a + q3 * a * a * a), 2.0 * q2 * a + 3.0 * q3 * a * a

    def thrust(self, w: np.ndarray) -> np.ndarray:
        """True thrust (N) at shaft speed ``w`` (rad/s)."""
        a = np.abs(w)
        fwd = w >= 0.0
        c2 = np.where(fwd, self.c2_fwd, self.c2_rev)
        c3 = np.where(fwd, self.c3_fwd, self.c3_rev)
        return np.sign(w) * (c2 * a * a + c3 * a * a * a)

    def supply_current(self, duty: np.ndarray, u: np.ndarray, motor_current: np.ndarray,
                       driving: np.ndarray) -> np.ndarray:
        """Current each ESC draws from the supply (A; negative when it regenerates)."""
        return np.where(driving & (duty > 0.0),
                        duty * np.sign(u) * motor_current + self.idle_current, 0.0)

    def steady_state(self, u: np.ndarray, supply: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Steady shaft speed (rad/s), thrust (N) and supply current (A) at constant inputs
        and supplies (Newton on k_e (V_m - k_e w) / R = Q(w); for checks and the fit)."""
        u = np.clip(np.asarray(u, dtype=float), -VOLTAGE_LIMIT, VOLTAGE_LIMIT)
        supply = np.broadcast_to(np.asarray(supply, dtype=float), u.shape)
        d = self.duty(u, supply)
        s = np.sign(u)
        vm = d * supply  # magnitude; the steady speed has the sign of u
        g = self.ke / self.resistance
        w = vm / self.ke  # no-load speed: above the root, Newton descends monotonically
        for _ in range(60):
            load, slope = self.load_torque(s * w)
            f = g * (vm - self.ke * w) - load * s
            w_next = np.maximum(w - f / (-g * self.ke - slope), 0.0)
            if np.all(np.abs(w_next - w) <= 1e-12 * (1.0 + w)):
                w = w_next
                break
            w = w_next
        w = s * w
        i_m = (s * vm - self.ke * w) / self.resistance
        driving = d > 0.0
        return w, self.thrust(w), self.supply_current(d, u, np.where(driving, i_m, 0.0),
                                                      driving)

    def telemetry_speed(self, mean_speed: np.ndarray) -> np.ndarray:
        """The speed the ESC reports for a mean speed: eRPM quantised, back in rad/s."""
        erpm = mean_speed * RPM_PER_RAD_S * self.pole_pairs
        quantised = np.round(erpm / self.erpm_resolution) * self.erpm_resolution
        return quantised / (self.pole_pairs * RPM_PER_RAD_S)
