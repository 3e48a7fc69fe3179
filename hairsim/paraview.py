"""What the VTU series carries for ParaView besides positions and velocities: per-particle
``strain``, ``nailed`` and ``strand`` arrays, the object names as field data, and the
colliders as a second block of the series (``mesh/colliders_NNNNN.vtu``, ``part="1"`` in
``sim.pvd``; the objects are ``part="0"``).

Point arrays of a frame (output order, created particles last):

* ``strain`` (n,) float64: the largest |(|dx| - r) / r| over the stretch-role springs
  (``hairsim.mesh.roles``: a mesh's own edges) that touch the particle, 0 for a particle
  on none (hair's virtual frame particles are not written, cloth's shear diagonals and
  hair's frame springs are not stretch); its maximum is the frame's ``max_strain``;
* ``nailed`` (n,) uint8: 1 where inv_mass == 0 (nailed or scripted) at that frame;
* ``strand`` (n,) int32: a hair particle's strand, numbered 0, 1, ... over the scene's
  hair objects in scene order and each object's strands in order (``Body.strands``),
  the same on every particle of a strand; -1 for every other particle.

Field data ``object_names`` (UInt8): the objects' names in object_id order, each UTF-8
encoded and followed by a NUL byte (``names_of`` decodes it; a particle whose
``object_id`` equals the number of names was created during the run). meshio cannot
write VTK string arrays (and its reader refuses them), so the names are bytes, which
meshio and VTK's XML readers both read back.

The collider file holds every collider as triangles (float32 points, to keep the file a
few kB: about 3 kB for a sphere, 4 kB for a capsule, 1 kB for a plane), with the point array
``collider_id`` (int32, the collider's index in the scene's ``[[collider]]`` list) and
field data ``collider_kinds`` (the kinds, encoded like ``object_names``): a sphere as a
UV sphere (``RINGS`` x ``SEGMENTS``) at its centre at the frame's time, a capsule as a
cylinder with two hemispheres, a plane as a square ``PLANE_SIZE`` times the scene's size
wide (the diagonal of its particles' rest bounding box, at least 0.25 m), centred at the
projection of that box's centre onto the plane (as the USD export's plane).
"""

from __future__ import annotations

import numpy as np

from . import collide
from .forces import Springs
from .mesh.roles import STRETCH, roles_of

#: UV-sphere resolution of sphere and capsule colliders: rings of latitude (poles apart)
#: and segments of longitude. A sphere is (RINGS - 1) * SEGMENTS + 2 points.
RINGS, SEGMENTS = 8, 16
#: A plane collider's square side, in multiples of the scene's size (as ``hairsim.usd``).
PLANE_SIZE = 4.0
COLLIDER_PREFIX = "colliders_"


def collider_name(k: int) -> str:
    return f"{COLLIDER_PREFIX}{k:05d}.vtu"


def part_of(rel: str) -> int:
    """The PVD part of a frame file: 1 for a collider file, 0 for the objects' mesh."""
    return 1 if rel.rsplit("/", 1)[-1].startswith(COLLIDER_PREFIX) else 0


def encode_names(names) -> np.ndarray:
    """Names as one UInt8 array: each UTF-8 encoded, followed by a NUL byte."""
    return np.frombuffer(b"".join(str(n).encode() + b"\0" for n in names), dtype=np.uint8).copy()


def names_of(data) -> list[str]:
    """The names ``encode_names`` encoded (a field-data array read back)."""
    return [b.decode() for b in bytes(np.asarray(data, dtype=np.uint8)).split(b"\0")[:-1]]


class FrameArrays:
    """The extra point arrays and field data of a scene's frames (``point_data``)."""

    def __init__(self, scene):
        layout = scene.layout
        self.n_written = layout.n_written
        self.field_data = {"object_names": encode_names(b.name for b in layout.bodies)}
        self.strand = np.full(layout.n_written, -1, dtype=np.int32)
        count = 0
        for b, body in enumerate(layout.bodies):
            if body.kind == "hair":
                for s in body.strands:
                    self.strand[layout.written_offsets[b] + np.asarray(s, dtype=np.int64)] = count
                    count += 1
        self.springs = []  # (force, mask of its stretch springs)
        ends = []
        for force in scene.system.forces:
            if isinstance(force, Springs) and force.m:
                mask = roles_of(force) == STRETCH
                if mask.any():
                    self.springs.append((force, mask))
                    ends.append(force.idx[mask])
        ends = np.concatenate(ends).reshape(-1) if ends else np.zeros(0, np.int64)
        # per-particle maxima by sorting the springs' ends once: reduceat is exact and
        # independent of the thread count
        self.order = np.argsort(ends, kind="stable")
        sorted_ends = ends[self.order]
        self.starts = np.flatnonzero(np.r_[True, sorted_ends[1:] != sorted_ends[:-1]]) if len(ends) else self.order
        self.touched = sorted_ends[self.starts]

    def strain(self, x: np.ndarray) -> np.ndarray:
        """(n_state,) the largest |strain| of the stretch springs touching each particle."""
        out = np.zeros(x.shape[0])
        if not self.springs:
            return out
        per_spring = np.concatenate([np.abs(f.strain(x))[mask] for f, mask in self.springs])
        values = np.repeat(per_spring, 2)[self.order]
        out[self.touched] = np.maximum.reduceat(values, self.starts)
        return out

    def point_data(self, state, idx: np.ndarray) -> dict:
        """{strain, nailed, strand} of the output particles ``idx`` (state indices)."""
        created = len(idx) - self.n_written
        return {"strain": self.strain(state.x)[idx],
                "nailed": (state.inv_mass[idx] == 0).astype(np.uint8),
                "strand": np.concatenate([self.strand, np.full(created, -1, np.int32)])}


def scene_box(scene):
    """(lo, hi) (3,) [m]: the bounding box of the written particles' rest positions."""
    pts = [b.x[:b.n_written] for b in scene.layout.bodies if b.n_written]
    if not pts:
        return np.zeros(3), np.ones(3)
    pts = np.concatenate(pts)
    return pts.min(axis=0), pts.max(axis=0)


def _basis(axis):
    """Unit axis n and two unit vectors u, w with u x w = n."""
    n = np.asarray(axis, dtype=np.float64)
    n = n / np.linalg.norm(n)
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return n, u, np.cross(n, u)


def capsule_mesh(a, b, radius: float):
    """Points (p, 3) and outward triangles (t, 3) of a capsule around segment a-b (a UV
    sphere when a == b): rings above the equator around b, below it around a."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    length = float(np.linalg.norm(b - a))
    n, u, w = _basis((b - a) if length > 0 else (0.0, 0.0, 1.0))
    phi = 2 * np.pi * np.arange(SEGMENTS) / SEGMENTS
    around = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w  # (SEGMENTS, 3)
    rings = []
    for k in range(1, RINGS):
        theta = np.pi * k / RINGS
        centres = ([b] if 2 * k <= RINGS else []) + ([a] if 2 * k >= RINGS else [])
        if length == 0:
            centres = centres[:1]
        for c in centres:
            rings.append(c + radius * (np.sin(theta) * around + np.cos(theta) * n))
    points = np.concatenate([[b + radius * n]] + rings + [[a - radius * n]])
    top, bottom, count = 0, len(points) - 1, len(rings)
    j = np.arange(SEGMENTS)
    nxt = (j + 1) % SEGMENTS
    tris = [np.stack([np.full(SEGMENTS, top), 1 + j, 1 + nxt], axis=1)]
    for r in range(count - 1):
        p, q = 1 + r * SEGMENTS, 1 + (r + 1) * SEGMENTS
        tris += [np.stack([p + j, q + j, q + nxt], axis=1), np.stack([p + j, q + nxt, p + nxt], axis=1)]
    last = 1 + (count - 1) * SEGMENTS
    tris.append(np.stack([np.full(SEGMENTS, bottom), last + nxt, last + j], axis=1))
    return points, np.concatenate(tris).astype(np.int64)


def plane_mesh(point, normal, lo, hi):
    """The 4 corners and 2 triangles of a plane collider's drawn square."""
    n, u, w = _basis(normal)
    centre = 0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
    at = centre - np.dot(centre - np.asarray(point, dtype=np.float64), n) * n
    half = 0.5 * PLANE_SIZE * max(float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))), 0.25)
    corners = np.array([at + half * (su * u + sw * w) for su, sw in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    return corners, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def collider_geometry(colliders, t: float, box):
    """Points (p, 3), triangles (t, 3) and per-point collider index of all colliders at
    time t [s]; ``box`` is the scene's (lo, hi) for the planes' size."""
    points, tris, ids, offset = [], [], [], 0
    for k, c in enumerate(colliders):
        if isinstance(c, collide.Sphere):
            centre = c.center_at(t)
            p, f = capsule_mesh(centre, centre, c.radius)
        elif isinstance(c, collide.Capsule):
            p, f = capsule_mesh(c.a, c.b, c.radius)
        else:
            p, f = plane_mesh(c.point, c.normal, *box)
        points.append(p)
        tris.append(f + offset)
        ids.append(np.full(len(p), k, dtype=np.int32))
        offset += len(p)
    return np.concatenate(points), np.concatenate(tris), np.concatenate(ids)


def colliders_vtu(colliders, t: float, box) -> bytes:
    """The collider file of a frame at time t [s] (see the module docstring)."""
    from .output import vtu_bytes_of

    points, tris, ids = collider_geometry(colliders, t, box)
    kinds = [type(c).__name__.lower() for c in colliders]
    return vtu_bytes_of(points.astype(np.float32), [("triangle", tris.astype(np.int32))], {"collider_id": ids},
                        {"collider_kinds": encode_names(kinds)})
