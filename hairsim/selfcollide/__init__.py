"""Self-collision of cloth and hair: a velocity filter after each substep, or each block
of substeps (Bridson, Fedkiw & Anderson 2002, "Robust Treatment of Collisions, Contact and
Friction for Cloth Animation", sections 6-7: the collision step of the explicit
integrators is ``[simulation] self_collision_dt``, 2 ms by default), in njit.

Every substep (or block of them, of length h) ends with a candidate motion: each particle
goes from x0 (the start) to x1 (after the integrator, strain limits, scripts and
colliders), at the average velocity u = (x1 - x0) / h. The filter changes u (and the end velocity v by the same amount) in
three stages, and sets x1 = x0 + h u:

1. Proximity (repulsion and friction). For every vertex-triangle and edge-edge pair of
   the self-colliding objects, with closest points at x0 a distance d apart along n,
   the relative normal velocity u_n is raised to at least (thickness - d) / h if d >=
   thickness (they may approach to the thickness, no closer), and to PUSH (thickness -
   d) / h if they are closer (a tenth of the overlap is recovered per substep). The
   impulse is shared by the four particles in proportion to their barycentric weights
   and inverse masses, so momentum is conserved; Coulomb friction takes up to mu times
   the normal change off the relative tangential velocity (Bridson's 7.2).
2. Continuous collision detection (Bridson's 6.4 and 7.1). Each pair's linear motion is
   tested for the times the four points are coplanar (a cubic in t, roots bracketed
   between its turning points and bisected); at a root where the points touch (within
   TOUCH x thickness) the pair is given a relative normal velocity of SEPARATE x
   thickness / h along the normal at that time. Passes repeat until no pair collides,
   at most CCD_PASSES times.
3. Impact zones (Provot 1997, Bridson's 7.4), the fail-safe: particles of pairs still
   colliding are merged into zones (union-find), and each zone moves with its members'
   mass-weighted mean velocity (a nailed member's velocity, if it has one). A zone
   moves as one translation, so its members cannot cross each other; zones grow until
   nothing collides. (Provot's zones move rigidly, with rotation; a translation is
   exact under linear motion, at the cost of the zone's spin.)

If the motion over the substep starts free of intersections, it ends free of them:
triangle meshes in linear motion can only begin to intersect at a vertex-face or an
edge-edge contact, and stage 3 ends with none. Pairs of one object whose rest distance
is under their thickness (mesh neighbours) never collide.

Everything runs serially in index order, so results are the same at any thread count.

The modules: ``packed`` (the primitives of a model), ``geometry`` (closest points,
coplanarity times), ``broadphase`` (the spatial hash and the candidate lists), ``pairs``
(one pair's proximity and continuous detection) and ``filter`` (the three stages,
``resolve``).
"""

from __future__ import annotations

from .broadphase import candidates, no_lists, overlapping, skin
from .filter import CCD_PASSES, PUSH, SEPARATE, ZONE_PASSES, resolve
from .geometry import closest_on_segments, closest_on_triangle, coplanar_times, point_triangle_distance, \
    segment_distance
from .packed import SelfContactPacked, empty, pack
from .pairs import TOUCH

__all__ = ["CCD_PASSES", "PUSH", "SEPARATE", "TOUCH", "ZONE_PASSES", "SelfContactPacked", "candidates",
           "closest_on_segments", "closest_on_triangle", "coplanar_times", "empty", "no_lists", "overlapping",
           "pack", "point_triangle_distance", "resolve", "segment_distance", "skin"]
