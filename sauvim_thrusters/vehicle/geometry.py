"""Thruster configuration matrix (paper Eq. 4-9): B = A T, A# and the nullspace.

Wrench order everywhere: [Fx, Fy, Fz, Mx, My, Mz] in the vehicle frame, named
surge, sway, heave, roll, pitch, yaw. Pure numpy.
"""

from __future__ import annotations

import numpy as np

AXES = ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')

# Relative singular-value threshold below which a direction counts as not spanned.
RANK_TOLERANCE = 1e-9


class GeometryError(ValueError):
    """The thrusters cannot produce some controlled direction."""


def thruster_configuration_matrix(positions: np.ndarray, directions: np.ndarray,
                                  center_of_mass: np.ndarray) -> np.ndarray:
    """6 x n TCM; column i = [u_i ; (r_i - r_cm) x u_i] (Eq. 4)."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    directions = np.asarray(directions, dtype=float).reshape(-1, 3)
    arms = positions - np.asarray(center_of_mass, dtype=float).reshape(3)
    return np.vstack([directions.T, np.cross(arms, directions).T])


def describe_direction(vector: np.ndarray, axes: tuple[str, ...]) -> str:
    """'0.71 roll + 0.71 pitch' for a unit wrench-space direction."""
    vector = vector / np.max(np.abs(vector))
    if vector[np.argmax(np.abs(vector))] < 0:
        vector = -vector
    terms = [f'{c:+.2f} {a}' for c, a in zip(vector, axes, strict=True) if abs(c) > 0.05]
    return ' '.join(terms).lstrip('+')


def uncontrollable_directions(A: np.ndarray, axes: tuple[str, ...]) -> list[str]:
    """Wrench directions (over ``axes``) that no thrust vector produces."""
    u, s, _ = np.linalg.svd(A, full_matrices=True)
    scale = s[0] if s.size and s[0] > 0 else 1.0
    rank = int(np.sum(s > RANK_TOLERANCE * scale)) if s.size else 0
    return [describe_direction(u[:, k], axes) for k in range(rank, A.shape[0])]


class Geometry:
    """TCM of the controlled axes with its pseudo-inverse and nullspace."""

    def __init__(self, positions: np.ndarray, directions: np.ndarray,
                 center_of_mass: np.ndarray, controlled_axes: tuple[str, ...] = AXES):
        self.controlled_axes = tuple(controlled_axes)
        self.axis_index = np.array([AXES.index(a) for a in self.controlled_axes])
        self.full = thruster_configuration_matrix(positions, directions, center_of_mass)
        self.matrix = self.full[self.axis_index]
        missing = uncontrollable_directions(self.matrix, self.controlled_axes)
        if missing:
            raise GeometryError(
                'the thrusters cannot span the controlled axes; uncontrollable direction(s): '
                + '; '.join(missing)
                + ' (move or add thrusters, or drop axes from controlled_axes)')
        self.pinv = np.linalg.pinv(self.matrix)  # Eq. 5
        n = self.matrix.shape[1]
        self.nullspace_projector = np.eye(n) - self.pinv @ self.matrix  # Eq. 8
        _, s, vt = np.linalg.svd(self.matrix)
        self.nullspace_basis = vt[len(self.controlled_axes):].T  # n x (n - m), orthonormal

    @property
    def n_thrusters(self) -> int:
        return self.matrix.shape[1]

    def select(self, wrench6: np.ndarray) -> np.ndarray:
        """Controlled components of a full 6-vector."""
        return np.asarray(wrench6, dtype=float)[self.axis_index]

    def wrench(self, thrusts: np.ndarray) -> np.ndarray:
        """Full 6-axis body wrench B = A T (uncontrolled axes included)."""
        return self.full @ thrusts

    def particular_solution(self, wrench6: np.ndarray) -> np.ndarray:
        """Minimum-norm thrusts T = A# B (Eq. 6)."""
        return self.pinv @ self.select(wrench6)
