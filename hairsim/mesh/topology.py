"""What a mesh file converts to: points plus segment, triangle and tetrahedron cells."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Topology:
    """Points and the three cell kinds hairsim simulates.

    Attributes
    ----------
    points : ndarray (n, 3) float64
        Positions [m].
    lines : ndarray (a, 2) int64
        Segments (hair).
    triangles : ndarray (b, 3) int64
        Triangles (cloth).
    tetra : ndarray (c, 4) int64
        Tetrahedra (volumes), positively oriented.
    extra_points : ndarray (e, 3) float64
        Points added by conversions (hexahedron centres), numbered n .. n+e-1 in the
        cells; a volume simulates and writes them after the points.
    source : str
        The file it came from ("" for generated topology).
    notes : list of str
        One-line remarks about conversions made (e.g. "reoriented 3 inverted tetrahedra").
    """

    points: np.ndarray
    lines: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))
    tetra: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.int64))
    extra_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    source: str = ""
    notes: list = field(default_factory=list)

    def __post_init__(self):
        self.points = np.ascontiguousarray(self.points, dtype=np.float64).reshape(-1, 3)
        self.lines = np.ascontiguousarray(self.lines, dtype=np.int64).reshape(-1, 2)
        self.triangles = np.ascontiguousarray(self.triangles, dtype=np.int64).reshape(-1, 3)
        self.tetra = np.ascontiguousarray(self.tetra, dtype=np.int64).reshape(-1, 4)
        self.extra_points = np.ascontiguousarray(self.extra_points, dtype=np.float64).reshape(-1, 3)

    @property
    def all_points(self) -> np.ndarray:
        """Points followed by the extra (conversion) points, (n + e, 3)."""
        return np.concatenate([self.points, self.extra_points]) if len(self.extra_points) else self.points

    def counts(self) -> dict:
        return {"points": len(self.points), "lines": len(self.lines), "triangles": len(self.triangles),
                "tetra": len(self.tetra), "extra_points": len(self.extra_points)}
