"""Procedural geometry, so that scenes and benchmarks need no files."""

from __future__ import annotations

import numpy as np


def grid_points(nx: int, ny: int, width: float, height: float) -> np.ndarray:
    """(nx*ny, 3) points of a grid in the z = 0 plane; point (row i, column j) is i*nx + j
    at (j*width/(nx-1), i*height/(ny-1), 0)."""
    if nx < 2 or ny < 2:
        raise ValueError("a grid needs at least 2 x 2 points")
    j, i = np.meshgrid(np.arange(nx), np.arange(ny))
    x = np.zeros((nx * ny, 3))
    x[:, 0] = (j.ravel() * (width / (nx - 1)))
    x[:, 1] = (i.ravel() * (height / (ny - 1)))
    return x


def grid_springs(nx: int, ny: int) -> dict:
    """Spring index pairs of an nx x ny grid, by family, in the fixed order of the
    benchmark problem (shared/bench-cloth-problem.md): structural (row neighbours, then
    column neighbours), shear (both diagonals), bending (skip one, rows then columns).

    Returns {"structural", "shear", "bending"} -> (m, 2) int64 arrays.
    """
    p = np.arange(nx * ny).reshape(ny, nx)
    pairs = lambda a, b: np.stack([a.ravel(), b.ravel()], axis=1).astype(np.int64)
    structural = np.concatenate([pairs(p[:, :-1], p[:, 1:]), pairs(p[:-1, :], p[1:, :])])
    shear = np.concatenate([pairs(p[:-1, :-1], p[1:, 1:]), pairs(p[:-1, 1:], p[1:, :-1])])
    bending = np.concatenate([pairs(p[:, :-2], p[:, 2:]), pairs(p[:-2, :], p[2:, :])])
    return {"structural": structural, "shear": shear, "bending": bending}


def _strand_topology(strand_points: list) -> "Topology":
    from .topology import Topology

    points, lines, start = [], [], 0
    for p in strand_points:
        points.append(p)
        k = len(p)
        lines.append(np.stack([np.arange(start, start + k - 1), np.arange(start + 1, start + k)], axis=1))
        start += k
    return Topology(np.concatenate(points), np.concatenate(lines))


def _check_strand_args(count, segments, length):
    if count < 1 or segments < 1:
        raise ValueError("strands need count >= 1 and segments >= 1")
    if not length > 0:
        raise ValueError("strand length must be > 0")


def straight_strands(roots, direction=(0.0, 0.0, -1.0), length=0.3, segments=20):
    """Straight strands from each root (k, 3) along ``direction``; root is each strand's
    first (lowest-index) point."""
    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    _check_strand_args(len(roots), segments, length)
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    s = np.linspace(0.0, length, segments + 1)
    return _strand_topology([r + s[:, None] * d for r in roots])


def helix_strands(roots, direction=(0.0, 0.0, -1.0), length=0.3, segments=20, radius=0.01, turns=3.0):
    """Curly strands: helices of ``radius`` [m] and ``turns`` over their ``length`` (along the axis)."""
    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
    _check_strand_args(len(roots), segments, length)
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    e1 = np.cross(d, np.eye(3)[np.argmin(np.abs(d))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    s = np.linspace(0.0, 1.0, segments + 1)
    phase = 2 * np.pi * turns * s
    offset = radius * (np.cos(phase)[:, None] * e1 + np.sin(phase)[:, None] * e2) - radius * e1
    return _strand_topology([r + length * s[:, None] * d + offset for r in roots])


def grow_strands(points, normals, length=0.2, segments=20, curl_radius=0.0, turns=3.0):
    """Strands grown from surface points (k, 3) along their normals (k, 3): hair on a head."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if len(points) != len(normals):
        raise ValueError("grow_strands needs one normal per point")
    parts = []
    for p, nrm in zip(points, normals):
        top = (helix_strands if curl_radius > 0 else straight_strands)(
            [p], nrm, length, segments, *((curl_radius, turns) if curl_radius > 0 else ()))
        parts.append(top.points)
    return _strand_topology(parts)


def sphere_points(count, radius=0.1, center=(0.0, 0.0, 0.0), cap_angle=180.0, axis=(0.0, 0.0, 1.0)):
    """``count`` points spread evenly (Fibonacci lattice) over a spherical cap of half-angle
    ``cap_angle`` [deg] about ``axis``, and their outward normals."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    k = np.arange(count) + 0.5
    cos_t = 1 - (1 - np.cos(np.radians(cap_angle))) * k / count
    phi = np.pi * (1 + 5**0.5) * k
    sin_t = np.sqrt(1 - cos_t**2)
    local = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=1)
    e1 = np.cross(axis, np.eye(3)[np.argmin(np.abs(axis))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    normals = local[:, :1] * e1 + local[:, 1:2] * e2 + local[:, 2:] * axis
    return np.asarray(center, dtype=np.float64) + radius * normals, normals


def cloth_grid(nx, ny, width=1.0, height=1.0):
    """A rectangular cloth in the z = 0 plane: points as in ``grid_points``, each quad split
    into two triangles along its (i, j)-(i+1, j+1) diagonal."""
    from .topology import Topology

    x = grid_points(nx, ny, width, height)
    p = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = p[:-1, :-1].ravel(), p[:-1, 1:].ravel(), p[1:, 1:].ravel(), p[1:, :-1].ravel()
    tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return Topology(x, triangles=tris)


def tet_box(k, size=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0)):
    """A box of k^3 cubes (or kx x ky x kz cells for k a triple), each split into the 6
    Kuhn tetrahedra along its main diagonal (consistent across neighbours: every shared
    face gets the same diagonal)."""
    from .topology import Topology

    counts = np.broadcast_to(np.asarray(k, dtype=np.int64), (3,))
    if np.any(counts < 1):
        raise ValueError("tet_box needs k >= 1 cells along each axis")
    size = np.asarray(size, dtype=np.float64)
    g = np.stack(np.meshgrid(*[np.arange(c + 1) for c in counts], indexing="ij"), -1).reshape(-1, 3)
    x = np.asarray(origin, dtype=np.float64) + g * size / counts
    index = lambda i, j, l: (i * (counts[1] + 1) + j) * (counts[2] + 1) + l
    cube = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1).reshape(-1, 3)
    unit = np.eye(3, dtype=np.int64)
    tets = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        v0 = cube
        v1 = v0 + unit[perm[0]]
        v2 = v1 + unit[perm[1]]
        v3 = v2 + unit[perm[2]]
        tet = np.stack([index(*v.T) for v in (v0, v1, v2, v3)], axis=1)
        tets.append(tet)
    tets = np.concatenate(tets)
    from .io import signed_volumes

    vol = signed_volumes(x, tets)
    tets[vol < 0] = tets[vol < 0][:, [0, 2, 1, 3]]
    return Topology(x, tetra=tets)


def vertex_normals(top) -> np.ndarray:
    """Area-weighted unit normals (n, 3) at the vertices of a triangle Topology."""
    x, tri = top.points, top.triangles
    if len(tri) == 0:
        raise ValueError("vertex normals need a triangle mesh")
    face = np.cross(x[tri[:, 1]] - x[tri[:, 0]], x[tri[:, 2]] - x[tri[:, 0]])  # length = 2 x area
    normals = np.zeros_like(x)
    for c in range(3):
        np.add.at(normals, tri[:, c], face)
    length = np.linalg.norm(normals, axis=1)
    return normals / np.where(length > 0, length, 1.0)[:, None]


def strands_on_surface(top, length=0.2, segments=20, curl_radius=0.0, turns=3.0, every=1):
    """Hair on a head: a strand grown from every ``every``-th vertex of a triangle surface
    Topology (a loaded mesh) along its area-weighted vertex normal."""
    normals = vertex_normals(top)
    used = np.unique(top.triangles)[::every]
    return grow_strands(top.points[used], normals[used], length, segments, curl_radius, turns)
