"""Test and demo meshes, numbered clockwise as seen from outside (the notes' convention)."""
from __future__ import annotations

import numpy as np


def orient_outward(vertices: np.ndarray, faces: np.ndarray, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Reorder each face of a mesh star-shaped about ``centre`` clockwise from outside:
    the notes' N = (V2 - V1) x (V3 - V2) then points inwards (towards ``centre``)."""
    tri = vertices[faces] - np.asarray(centre, float)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1])
    inward = np.sum(n * tri.mean(axis=1), axis=1) < 0
    out = faces.copy()
    out[~inward] = out[~inward][:, [0, 2, 1]]
    return out


def cube(size: float = 1.0):
    """A cube of side 2 * ``size`` about the origin: 8 vertices, 12 triangles."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * size
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return v, orient_outward(v, f)


def sphere(n_lat: int = 21, n_lon: int = 25, radius: float = 1.0):
    """A UV sphere: 2 * n_lon * (n_lat - 1) triangles (1,000 for the defaults)."""
    theta = np.linspace(0, np.pi, n_lat + 1)[1:-1]          # rings between the poles
    phi = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    v = np.concatenate([[[0, 1, 0]], ring, [[0, -1, 0]]]) * radius
    top, bottom = 0, len(v) - 1
    idx = 1 + np.arange((n_lat - 1) * n_lon).reshape(n_lat - 1, n_lon)
    nxt = np.roll(idx, -1, axis=1)
    faces = [np.stack([np.full(n_lon, top), idx[0], nxt[0]], axis=1),
             np.stack([np.full(n_lon, bottom), nxt[-1], idx[-1]], axis=1)]
    a, b, c, d = idx[:-1], idx[1:], nxt[1:], nxt[:-1]
    faces += [np.stack([a, b, c], axis=-1).reshape(-1, 3), np.stack([a, c, d], axis=-1).reshape(-1, 3)]
    f = np.concatenate(faces).astype(np.int64)
    return v, orient_outward(v, f)


def cyclic_strips():
    """(vertices, faces, colours): three strips along the sides of a triangle, overlapping at the
    corners; each one near at its head (z = -4) and far at its tail (z = -7), so at every corner
    the strip arriving is in front of the strip leaving: A over B, B over C, C over A -- no depth
    order of whole polygons paints it right (the painter's algorithm's cyclic-overlap failure)."""
    corners = [np.array([np.cos(a), np.sin(a)]) * 2.2 for a in np.radians([90, 210, 330])]
    verts, faces = [], []
    for k in range(3):
        tail, head = corners[k], corners[(k + 1) % 3]
        u = (head - tail) / np.linalg.norm(head - tail)
        n = np.array([-u[1], u[0]]) * 0.45
        t0, h0 = tail - 0.9 * u, head + 0.9 * u
        quad = [(*(t0 + n), -7.0), (*(h0 + n), -4.0), (*(h0 - n), -4.0), (*(t0 - n), -7.0)]
        b = len(verts)
        verts += quad
        faces += [[b, b + 1, b + 2], [b, b + 2, b + 3]]
    return np.array(verts, float), np.array(faces, dtype=np.int64), np.repeat(np.eye(3), 2, axis=0)


def piercing_pair():
    """(vertices, faces): one triangle passing through another (the painter's other failure)."""
    v = [[-2, -1.5, -5], [2, -1.5, -5], [0, 1.8, -5], [-1.5, 0, -3.5], [1.5, 0.3, -7], [1.5, -0.6, -7]]
    return np.array(v, float), np.array([[0, 1, 2], [3, 4, 5]], dtype=np.int64)
