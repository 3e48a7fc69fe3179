"""The self-colliding primitives of a model, packed for the filter: every vertex, triangle
and edge of the objects with ``self_collision``, with its object, half thickness, friction
and rest position (mesh neighbours, close at rest, never collide)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class SelfContactPacked(NamedTuple):
    points: np.ndarray  # (P,) int64 colliding vertices
    point_obj: np.ndarray  # (P,) int64 object of each
    point_half: np.ndarray  # (P,) [m] half its object's thickness
    point_mu: np.ndarray  # (P,) Coulomb coefficient
    point_rest: np.ndarray  # (P, 3) [m] rest position
    tris: np.ndarray  # (T, 3) int64
    tri_obj: np.ndarray
    tri_half: np.ndarray
    tri_mu: np.ndarray
    tri_rest: np.ndarray  # (T, 3, 3)
    edges: np.ndarray  # (E, 2) int64 (cloth edges and hair segments)
    edge_obj: np.ndarray
    edge_half: np.ndarray
    edge_mu: np.ndarray
    edge_rest: np.ndarray  # (E, 2, 3)
    interval: float  # [s] the longest motion filtered as one (a block of substeps)


def empty() -> SelfContactPacked:
    z, zi = np.zeros(0), np.zeros(0, np.int64)
    return SelfContactPacked(zi, zi, z, z, np.zeros((0, 3)), np.zeros((0, 3), np.int64), zi, z, z,
                             np.zeros((0, 3, 3)), np.zeros((0, 2), np.int64), zi, z, z, np.zeros((0, 2, 3)), 0.0)


def _unique_edges(tris: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0) if len(e) else np.zeros((0, 2), np.int64)


def pack(objects, x_rest: np.ndarray, interval: float = 0.0) -> SelfContactPacked:
    """The packed self-contact of ``objects``: (triangles (T, 3), segments (S, 2), thickness
    [m], friction) per object, in global particle indices; ``x_rest`` (n, 3) the rest
    positions; ``interval`` [s] the longest block of substeps filtered as one (0: every
    substep)."""
    if not objects:
        return empty()
    pts, tri, edg = [], [], []
    for k, (tris, segs, thickness, mu) in enumerate(objects):
        tris = np.asarray(tris, np.int64).reshape(-1, 3)
        edges = np.unique(np.concatenate([_unique_edges(tris), np.sort(np.asarray(segs, np.int64).reshape(-1, 2),
                                                                       axis=1)]), axis=0)
        p = np.unique(np.concatenate([tris.ravel(), edges.ravel()]))
        half = 0.5 * float(thickness)
        pts.append((p, np.full(len(p), k), np.full(len(p), half), np.full(len(p), float(mu))))
        tri.append((tris, np.full(len(tris), k), np.full(len(tris), half), np.full(len(tris), float(mu))))
        edg.append((edges, np.full(len(edges), k), np.full(len(edges), half), np.full(len(edges), float(mu))))

    def cat(parts, j, dtype, shape):
        arrays = [np.asarray(q[j], dtype).reshape((-1,) + shape) for q in parts]
        return np.ascontiguousarray(np.concatenate(arrays))

    points, tris, edges = cat(pts, 0, np.int64, ()), cat(tri, 0, np.int64, (3,)), cat(edg, 0, np.int64, (2,))
    x_rest = np.asarray(x_rest, dtype=np.float64)
    return SelfContactPacked(points, cat(pts, 1, np.int64, ()), cat(pts, 2, np.float64, ()), cat(pts, 3, np.float64, ()),
                             np.ascontiguousarray(x_rest[points]),
                             tris, cat(tri, 1, np.int64, ()), cat(tri, 2, np.float64, ()), cat(tri, 3, np.float64, ()),
                             np.ascontiguousarray(x_rest[tris]),
                             edges, cat(edg, 1, np.int64, ()), cat(edg, 2, np.float64, ()),
                             cat(edg, 3, np.float64, ()), np.ascontiguousarray(x_rest[edges]), float(interval))
