"""A simulated object (hair, cloth, volume or free particles) as data: what a mesh builder
returns. ``hairsim.scene.assemble`` turns bodies into one System."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..forces import AltitudeSprings


@dataclass
class Body:
    """One object's particles and internal forces, with local particle indices.

    Attributes
    ----------
    name, kind : str
        ``kind`` is one of hair, cloth, volume, particles.
    x : ndarray (n, 3) float64
        Rest positions [m]: the ``n_written`` written particles first, then virtual ones.
    mass : ndarray (n,) float64
        Lumped masses [kg].
    n_written : int
        Particles written to output; the rest are virtual (simulated, never written).
    springs : dict str -> Springs
        Springs by family (stretch, bend, torsion, shear, ...), local indices.
    altitude : AltitudeSprings or None
    nailed : ndarray (k,) int64
        Local indices of nailed particles.
    cells : dict str -> ndarray
        Output cells on written particles: "line" (a, 2), "triangle" (b, 3), "tetra" (c, 4).
    strands : list of ndarray
        Hair only: each strand's written particle indices from root to tip.
    notes : list of str
    v0 : ndarray (n, 3) float64 or None
        Initial velocities [m/s] (None: at rest).
    air_drag : ndarray (n,) float64 or None
        Air-drag coefficient of each particle [N s/m] (``hairsim.forces.air``), or None.
    air_normal : bool
        The air acts on the normal component only (cloth: on the "triangle" cells).
    forces : list
        Other internal forces on local indices (each with ``reindexed(g)`` and a class
        ``concatenate``): the volume springs of a soft solid.
    bend_stencil : ndarray (m_alt, 3) int64 or None
        For each altitude term that samples the curvature at one particle from its two
        in-line neighbours (cloth bending): (centre, neighbour, neighbour); -1 rows for
        the other terms. ``clamped_altitude`` reads it.
    """

    name: str
    kind: str
    x: np.ndarray
    mass: np.ndarray
    n_written: int
    springs: dict
    altitude: AltitudeSprings | None = None
    nailed: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    cells: dict = field(default_factory=dict)
    strands: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    v0: np.ndarray | None = None  # initial velocities (n, 3) [m/s], or None (at rest)
    air_drag: np.ndarray | None = None
    air_normal: bool = False
    forces: list = field(default_factory=list)
    bend_stencil: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def counts(self) -> dict:
        out = {"particles": self.n_written, "virtual": self.n - self.n_written}
        out.update({f"{name} springs": s.m for name, s in self.springs.items()})
        if self.altitude is not None:
            out["altitude springs"] = self.altitude.m
        for force in self.forces:
            out[force.label] = force.m
        return out

    def clamped_altitude(self) -> AltitudeSprings | None:
        """The altitude terms with the nailed particles as clamps: a curvature sample
        centred on a nailed particle with one neighbour nailed and the other free lies on
        the edge of a held region, and counts twice. The nailed row behind it stands for
        the mirror ghost of a clamped edge: the one-sided curvature is twice the sampled
        one (4x the energy) over half the spacing (the free side's half Voronoi length),
        which makes the clamp second order (Euler-Bernoulli's cantilever at x = 0, not
        half a spacing behind it), as hair's clamped roots are."""
        a = self.altitude
        if a is None or self.bend_stencil is None or not len(self.nailed):
            return a
        if self.bend_stencil.shape[0] != a.m:
            raise ValueError(f"{self.name}: {self.bend_stencil.shape[0]} bending stencils for {a.m} altitude terms")
        held = np.zeros(self.n, dtype=bool)
        held[self.nailed] = True
        c, p, q = self.bend_stencil.T
        sample = c >= 0
        edge = sample & held[np.where(sample, c, 0)] & (held[np.where(sample, p, 0)] != held[np.where(sample, q, 0)])
        if not edge.any():
            return a
        scale = np.where(edge, 2.0, 1.0)
        return AltitudeSprings(a.idx, a.kind, a.rest, a.ks * scale, a.kd * scale)
