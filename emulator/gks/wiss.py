"""Segment storage on the host: what every segment holds, and the WISS (ISO 7942 4.7.6).

GKS keeps a segment's primitives with the attributes and the clipping rectangle
they were created with; the segment transformation is applied first, the
clipping rectangle after it (ISO 7942 4.7.4: "clipping ... is performed after
segment transformation").  The workstation's display processor can move a
segment by its matrix, but it cannot clip; so the host keeps, for every
segment it created, the primitives it sent (NDC, *before* any clipping) with
their clipping rectangles (``SegmentRecord``).  From that record it can

* send a segment transformation to the display processor as it is when the moved
  primitives stay inside their clipping rectangles (the common case, and fast),
  and otherwise regenerate the segment on the workstation: the primitives moved
  by the matrix on the host, clipped, and stored again (``Segments._apply_transformation``);
* replay a segment into another workstation or segment: ASSOCIATE SEGMENT WITH
  WORKSTATION, COPY SEGMENT TO WORKSTATION and INSERT SEGMENT read the
  workstation-independent segment storage, which GKS opens as a workstation of
  category WISS (``open_workstation(id, "", gks.WISS)``).  A segment is in the WISS
  when the WISS workstation was active while the segment was created; errors 27
  (no WISS open) and 124 (not in the WISS) are the function table's host rules.

A segment's meshes (3-D output, ``emulator.gks.three_d``) are kept in its record too, as the
MESH commands sent; a replay sends them again with the replay's 2-D matrix composed into
MESH's own matrix (``moved_mesh``), which the workstation applies to the mesh's projected
picture, so copied, inserted, associated and regenerated segments carry their meshes.

The WISS is a workstation without a line (``WissWorkstation``): it takes the same
calls as one, keeps nothing but which segments it holds, and answers no inquiry
(36).
"""
from __future__ import annotations

import numpy as np

from firmware import protocol as P
from firmware.gks_errors import GKSError

F = P.FunctionId
WS_TYPE_WISS = 3000            # GKS workstation category WISS; not a device of the registry
NO_CLIP = (-np.inf, np.inf, -np.inf, np.inf)
IDENTITY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_POINTS = frozenset((int(F.POLYLINE), int(F.POLYMARKER), int(F.FILL_AREA)))
# the segment attributes a workstation keeps, by function (replayed after a regeneration)
SEGMENT_ATTRIBUTE_FUNCTIONS = (int(F.SET_VISIBILITY), int(F.SET_HIGHLIGHTING), int(F.SET_SEGMENT_PRIORITY),
                               int(F.SET_DETECTABILITY))


class SegmentRecord:
    """One segment as GKS stores it: its primitives (NDC, unclipped) with their clipping rectangles,
    the attribute calls among them, and its segment attributes."""

    __slots__ = ("name", "items", "initial_attributes", "matrix", "attributes", "baked")

    def __init__(self, name: int, initial_attributes: dict):
        self.name = name
        # (function id, payload, clipping rectangle or None for an attribute, bounding box or None)
        self.items: list[tuple[int, bytes, tuple | None, np.ndarray | None]] = []
        self.initial_attributes = dict(initial_attributes)   # attributes in force at CREATE SEGMENT
        self.matrix = IDENTITY.copy()
        self.attributes: dict[int, tuple] = {}                # SET VISIBILITY ... -> its arguments
        self.baked: set[int] = set()        # workstations whose copy holds the matrix in its coordinates

    def add_attribute(self, fid: int, payload: bytes) -> None:
        self.items.append((int(fid), payload, None, None))

    def add_mesh(self, payload: bytes) -> None:
        """A MESH command of the segment (a 3-D output primitive: no clipping rectangle, no 2-D
        points; ``moved_mesh`` moves it)."""
        self.items.append((int(F.MESH), payload, None, None))

    def add_primitive(self, fid: int, payload: bytes, clip: tuple, points: np.ndarray) -> None:
        if points.size == 0:
            return
        box = np.array([points.min(axis=0), points.max(axis=0)])
        corners = np.array([[box[0, 0], box[0, 1]], [box[1, 0], box[0, 1]], [box[1, 0], box[1, 1]],
                            [box[0, 0], box[1, 1]]])
        self.items.append((int(fid), payload, tuple(clip), corners))

    def fits(self, matrix: np.ndarray, window=(0.0, 1.0, 0.0, 1.0)) -> bool:
        """Whether every primitive moved by ``matrix`` stays inside its clipping rectangle (and the
        workstation window): the corners of its bounding box, moved, are inside (an affine map keeps a
        shape inside the moved box's hull)."""
        lin, off = matrix[:, :2], matrix[:, 2]
        for fid, _, clip, corners in self.items:
            if corners is None:
                continue
            q = corners @ lin.T + off
            x0, x1, y0, y1 = clip_and(clip, window)
            if q[:, 0].min() < x0 or q[:, 0].max() > x1 or q[:, 1].min() < y0 or q[:, 1].max() > y1:
                return False
        return True


def moved_mesh(payload: bytes, matrix: np.ndarray) -> bytes:
    """A stored MESH command moved by ``matrix`` (2x3 NDC): its own matrix (the projected picture's
    move, applied by the workstation) composed with it -- the mesh's 3-D data is not touched, so a
    copied or inserted mesh moves on the screen as the segment's 2-D primitives do, unclipped (GKS
    clipping rectangles apply to 2-D primitives; the 3-D picture is clipped by the view volume)."""
    if np.array_equal(matrix, IDENTITY):
        return payload
    cmd = P.decode_command(payload)
    own = np.vstack([np.asarray(cmd.args[4:10], dtype=np.float64).reshape(2, 3), [0.0, 0.0, 1.0]])
    both = (np.vstack([np.asarray(matrix, dtype=np.float64), [0.0, 0.0, 1.0]]) @ own)[:2]
    return P.encode_command(F.MESH, *cmd.args[:4], *(float(v) for v in both.reshape(-1)))


def clip_and(a, b) -> tuple:
    return (max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3]))


def transform_points(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    return points @ matrix[:, :2].T + matrix[:, 2]


class LinelessWorkstation:
    """A workstation GKS keeps on the host, with no line (the WISS, a metafile): it takes the calls
    GKS sends every workstation without waiting for anything, and refuses a call that needs an
    answer with ``refusal_number`` and ``refusal()``. Subclasses override what they do with a call."""

    is_wiss = False
    is_metafile = False
    refusal_number = 0

    def __init__(self, ws_id: int, connection: str, ws_type: int):
        self.ws_id, self.connection, self.ws_type = ws_id, connection, ws_type
        self.deferral = 0
        self.ws_window = (0.0, 1.0, 0.0, 1.0)
        self.batch: list[bytes] = []
        self.dead = ""

    def refusal(self) -> str:
        raise NotImplementedError

    def send(self, payload: bytes, fid: int) -> int:
        return 0

    def send_batch(self) -> None:
        pass

    def maybe_send(self) -> None:
        pass

    def flush(self, extra_wait_s: float = 0.0) -> None:
        pass

    def pump(self, wait_s: float = 0.0) -> None:
        pass

    def call(self, fid: int, *args, extra_wait_s: float = 0.0):
        raise GKSError(self.refusal_number, P.FUNCTIONS[fid].title if fid in P.FUNCTIONS else "", self.refusal())

    def connect(self) -> None:
        pass

    def close(self) -> None:
        pass


class WissWorkstation(LinelessWorkstation):
    """The workstation-independent segment storage as GKS opens it: a workstation of category
    WISS, with no line.  Segments created while it is active are in it (the kernel's segment
    table lists its identifier); it draws nothing and answers no inquiry (36)."""

    is_wiss = True
    refusal_number = 36

    def __init__(self, ws_id: int):
        super().__init__(ws_id, "", WS_TYPE_WISS)
        self.active = False
        self.creates: dict[int, int] = {}

    def refusal(self) -> str:
        return f"workstation {self.ws_id} is the WISS: ask a workstation with a display"
