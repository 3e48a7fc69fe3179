"""Spring roles: what each spring of a network stands for.

The builders label their springs, one role per spring:

* ``stretch``: the mesh's own edges, whose change of length is the material's stretch: a
  hair's segments, a cloth rectangle's four sides and the edges of its other triangles, a
  volume's tetrahedron edges, explicit particles' springs;
* ``shear``: a cloth rectangle's two diagonals (they change length when the cloth shears,
  and when it folds across a cell, with no stretch at all);
* ``frame``: a hair's frame springs, between each segment's virtual particle and its two
  ends (they hold the material frames that bending and twist act on).

The label is the attribute ``roles`` ((m,) str) on the Springs object (``tag``); springs
built without one are stretch springs (``roles_of``), as Witkin's chains are.
``hairsim.scene.assemble`` carries the labels into the scene's one Springs, and
``hairsim.diagnose`` reports the strain per role.
"""

from __future__ import annotations

import numpy as np

STRETCH, SHEAR, FRAME = "stretch", "shear", "frame"
ROLES = (STRETCH, SHEAR, FRAME)


def tag(springs, roles):
    """Label ``springs`` (a Springs of m springs) with ``roles``: one role for all, or one
    per spring. Returns ``springs``."""
    labels = np.broadcast_to(np.asarray(roles, dtype=str), (springs.m,)).copy()
    unknown = set(labels.tolist()) - set(ROLES)
    if unknown:
        raise ValueError(f"spring roles must be among {', '.join(ROLES)}, got {', '.join(sorted(unknown))}")
    object.__setattr__(springs, "roles", labels)  # Springs is a frozen dataclass
    return springs


def roles_of(springs) -> np.ndarray:
    """Each spring's role, (m,) str: its label, or ``stretch`` for springs without one."""
    labels = getattr(springs, "roles", None)
    if labels is None or len(labels) != springs.m:
        return np.full(springs.m, STRETCH)
    return labels


def cloth_roles(pairs: np.ndarray, rectangles: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Roles of a cloth's springs ``pairs`` (m, 2): ``stretch`` for a side of a rectangle
    (k, 4) (corners in order around the cell) or an edge of one of the other
    ``triangles`` (t, 3), ``shear`` for the rest (the rectangles' diagonals)."""
    pairs = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
    r = np.asarray(rectangles, dtype=np.int64).reshape(-1, 4)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    edges = np.concatenate([r[:, [0, 1]], r[:, [1, 2]], r[:, [2, 3]], r[:, [3, 0]],
                            t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    edges = np.sort(edges, axis=1)
    n = int(max(pairs.max(initial=0), edges.max(initial=0))) + 1
    on_edge = np.isin(pairs[:, 0] * n + pairs[:, 1], edges[:, 0] * n + edges[:, 1])
    return np.where(on_edge, STRETCH, SHEAR)
