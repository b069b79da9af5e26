"""Reading and filling the nodes' message fields: JointState keyed by thruster name, the six
wrench components, and the plausibility check every input passes (no NaN or Inf goes on)."""

from __future__ import annotations

import numpy as np

MAX_ABS_VALUE = 1e6  # larger wrench or speed components are rejected as implausible


def is_finite_and_plausible(values: np.ndarray) -> bool:
    # on Python floats (tolist), the quickest here; NaN fails the comparison, +-inf the bound
    return all(abs(v) <= MAX_ABS_VALUE for v in values.tolist())


class JointStateReader:
    """One field of a JointState keyed by thruster name, in config order.

    ``read`` returns the values or a rejection reason (str): unknown, missing or
    duplicated names, a length that does not match, or a non-finite value.
    """

    def __init__(self, names, field: str):
        self.names = list(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.field = field

    def read(self, msg):
        """``msg``: a JointState, a wire.DecodedJointState, or None (undecodable bytes)."""
        if msg is None:
            return 'not a JointState (undecodable message)'
        values = getattr(msg, self.field)
        names = msg.name if type(msg.name) is list else list(msg.name)
        if len(values) != len(names):
            return f'{len(names)} names but {len(values)} {self.field} values'
        if names != self.names:
            if len(set(names)) != len(names):
                return 'duplicated thruster names'
            unknown = [n for n in names if n not in self.index]
            if unknown:
                return f'unknown thruster name(s): {", ".join(unknown[:4])}'
            if len(names) != len(self.names):
                missing = [n for n in self.names if n not in set(names)]
                return f'missing thruster name(s): {", ".join(missing[:4])}'
        out = np.array(values, dtype=float)
        if not is_finite_and_plausible(out):
            return f'non-finite or implausibly large {self.field} value'
        if names != self.names:
            out = out[[names.index(n) for n in self.names]]
        return out


def wrench_to_array(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])


def fill_wrench(msg, values) -> None:
    """Set the six components of a WrenchStamped."""
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in values)
