"""Primitive assembly and clipping against the view volume, in homogeneous clip coordinates.

The notes (``001_...txt`` l. 749-751): "Vertices are transformed & lit, and primitives are
clipped to viewport in preparation for rasterization"; l. 826: "Primitives are clipped
appropriately, whatever corresponding adjustments made to colour & texture data".

Each plane is a 4-vector ``p``: a clip-space vertex ``v`` is inside when ``p . v >= 0``
(near: z + w >= 0, far: w - z >= 0).  A triangle is clipped against one plane at a time
(Sutherland-Hodgman, one plane per pass): 0 vertices inside -> dropped, 3 -> kept, 1 -> one
triangle, 2 -> two triangles.  Every vertex carries its attribute vector (clip position first,
then eye position, normal, colour ...), interpolated linearly in clip space as OpenGL does,
so the attributes stay perspective-correct.  All triangles of a pass are clipped at once with
numpy (no loop per triangle); the loop is over the planes (at most 6).

Near and far are clipped exactly.  Left/right/bottom/top are a *guard band* ``guard`` times
wider than the view volume: inside it, the rasteriser's bounding box clamped to the viewport
(the 2-D clip, a scissor) does the rest, and no window coordinate outgrows the integer
edge functions.
"""
from __future__ import annotations

import numpy as np

NEAR = np.array([0.0, 0.0, 1.0, 1.0])
FAR = np.array([0.0, 0.0, -1.0, 1.0])


def view_volume_planes(guard: float, guard_y: float | None = None) -> list[np.ndarray]:
    """Near, far, then the guard band's four sides (x within ``guard`` * w, y within
    ``guard_y`` * w, the same as x unless given)."""
    g = float(guard)
    gy = g if guard_y is None else float(guard_y)
    return [NEAR, FAR,
            np.array([1.0, 0.0, 0.0, g]), np.array([-1.0, 0.0, 0.0, g]),
            np.array([0.0, 1.0, 0.0, gy]), np.array([0.0, -1.0, 0.0, gy])]


def clip_triangles(attrs: np.ndarray, ids: np.ndarray, planes, counters: dict | None = None):
    """Clip triangles ``attrs`` (T, 3, K) (attrs[..., :4] clip xyzw) against each plane.

    Returns (attrs', ids') where ids' names each output triangle's input triangle (a
    clipped triangle may become two).  Winding is preserved.
    """
    a = np.asarray(attrs, dtype=np.float64)
    ids = np.asarray(ids, dtype=np.int64)
    for plane in planes:
        if len(a) == 0:
            break
        d = a[..., :4] @ plane                                 # (T, 3) signed distances
        inside = d >= 0
        n_in = inside.sum(axis=1)
        keep = n_in == 3
        one = n_in == 1
        two = n_in == 2
        if counters is not None:
            counters["clip_plane_tests"] = counters.get("clip_plane_tests", 0) + 3 * len(a)
            counters["triangles_clipped"] = counters.get("triangles_clipped", 0) + int(one.sum() + two.sum())
            counters["triangles_rejected"] = counters.get("triangles_rejected", 0) + int((n_in == 0).sum())
        out = [a[keep]]
        out_ids = [ids[keep]]
        if one.any():
            # rotate so the inside vertex comes first: (A in, B out, C out)
            r = np.argmax(inside[one], axis=1)
            A, B, C, dA, dB, dC = _rotated(a[one], d[one], r)
            ab = A + (dA / (dA - dB))[:, None] * (B - A)
            ac = A + (dA / (dA - dC))[:, None] * (C - A)
            out.append(np.stack([A, ab, ac], axis=1))
            out_ids.append(ids[one])
        if two.any():
            # rotate so the outside vertex comes last: (A in, B in, C out)
            r = (np.argmin(inside[two], axis=1) + 1) % 3
            A, B, C, dA, dB, dC = _rotated(a[two], d[two], r)
            bc = B + (dB / (dB - dC))[:, None] * (C - B)
            ca = C + (dC / (dC - dA))[:, None] * (A - C)
            out.append(np.stack([A, B, bc], axis=1))
            out.append(np.stack([A, bc, ca], axis=1))
            out_ids += [ids[two], ids[two]]
        a = np.concatenate(out, axis=0)
        ids = np.concatenate(out_ids)
        # keep input order (stable): clipped pieces sit where their triangle was
        order = np.argsort(ids, kind="stable")
        a, ids = a[order], ids[order]
    return a, ids


def _rotated(a: np.ndarray, d: np.ndarray, r: np.ndarray):
    n = np.arange(len(a))
    i0, i1, i2 = r, (r + 1) % 3, (r + 2) % 3
    return a[n, i0], a[n, i1], a[n, i2], d[n, i0], d[n, i1], d[n, i2]


def clip_segments(p0: np.ndarray, p1: np.ndarray, planes):
    """Clip segments (S, 4) -> (S, 4) in clip space against each plane (Liang-Barsky).

    Returns (t0, t1, keep): the parameter range of each segment inside every plane.
    """
    t0 = np.zeros(len(p0))
    t1 = np.ones(len(p0))
    keep = np.ones(len(p0), dtype=bool)
    for plane in planes:
        d0, d1 = p0 @ plane, p1 @ plane
        keep &= ~((d0 < 0) & (d1 < 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = d0 / (d0 - d1)
        enter = (d0 < 0) & (d1 >= 0)
        leave = (d0 >= 0) & (d1 < 0)
        t0 = np.where(enter, np.maximum(t0, t), t0)
        t1 = np.where(leave, np.minimum(t1, t), t1)
    keep &= t0 < t1
    return t0, t1, keep
