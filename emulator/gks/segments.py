"""GKS segments on the host: the names in use, where each is stored, and the segment functions.

Each call is checked by its function's rules in the protocol table (the course
notes' CREATE, DELETE and RENAME algorithms, ISO 7942 elsewhere), on the host's
state, before it is sent: a host user meets the same error number and message
as the workstation would give ("Can't delete an open segment", "Segments are
still open").
"""
from __future__ import annotations

import math

import numpy as np

from emulator.gks.clipping import _rect_inside, clip_polygon, clip_polyline
from emulator.gks.kernel import POINTS_PER_COMMAND, SGOP, WC, WSAC, F
from emulator.gks.wiss import (
    IDENTITY, SEGMENT_ATTRIBUTE_FUNCTIONS, SegmentRecord, clip_and, moved_mesh, transform_points,
)
from firmware import protocol as P
from firmware.gks_errors import GKSError

_PRIMITIVES = P.PRIMITIVES


class Segments:
    """The segment functions (a mixin of ``GKS``)."""

    def _seg_send(self, name: int, fid: int, *args) -> None:
        payload = P.encode_command(fid, *args)
        for ws_id in sorted(self._segments[name]):
            self._ws[ws_id].send(payload, fid)

    def create_segment(self, name: int) -> None:
        self._check(F.CREATE_SEGMENT, name)
        name = int(name)
        wss = [ws for ws in self._ws.values() if ws.active]
        self._segments[name] = {ws.ws_id for ws in wss}
        self._records[name] = SegmentRecord(name, self._attrs)
        for ws in wss:
            # pipelined; a workstation may refuse (301: its segment storage is full): then its
            # firmware refuses the segment's output until CLOSE SEGMENT, and the reply makes
            # the host forget the segment on that workstation (``_segment_refused``)
            ws.creates[ws.send(P.encode_command(F.CREATE_SEGMENT, name), F.CREATE_SEGMENT)] = name
        self._open_segment = name
        self._state = SGOP

    def close_segment(self) -> None:
        self._check(F.CLOSE_SEGMENT)
        name = self._open_segment
        self._seg_send(name, F.CLOSE_SEGMENT)
        self._open_segment = None
        self._state = WSAC
        if name in self._refused:                   # refused everywhere while it was open
            self._refused.discard(name)
            self._forget_segment(name)

    def _segment_refused(self, name: int, ws_id: int) -> None:
        """A workstation refused CREATE SEGMENT ``name`` (its reply came back with an error)."""
        where = self._segments.get(name)
        if where is None:
            return
        where.discard(ws_id)
        if not where:
            if name == self._open_segment:
                self._refused.add(name)            # still open here: forget it at its CLOSE
            else:
                self._forget_segment(name)

    def _forget_segment(self, name: int) -> None:
        if not self._segments.get(name):
            self._segments.pop(name, None)
            if name != self._open_segment:
                self._records.pop(name, None)

    def rename_segment(self, old: int, new: int) -> None:
        """RENAME SEGMENT, the notes' algorithm: 120 if either name is invalid, 125 if either
        segment is open ("Segments are still open"), 121 if the new name exists, 122 if the
        old segment does not."""
        self._check(F.RENAME_SEGMENT, old, new)
        old, new = int(old), int(new)
        self._seg_send(old, F.RENAME_SEGMENT, old, new)
        self._segments[new] = self._segments.pop(old)
        rec = self._records.pop(old, None)
        if rec is not None:
            rec.name = new
            self._records[new] = rec

    def delete_segment(self, name: int) -> None:
        self._check(F.DELETE_SEGMENT, name)
        name = int(name)
        self._seg_send(name, F.DELETE_SEGMENT, name)
        del self._segments[name]
        self._records.pop(name, None)

    def delete_segment_from_workstation(self, ws_id: int, name: int) -> None:
        self._check(F.DELETE_SEGMENT_FROM_WORKSTATION, ws_id, name)
        ws, name = self._ws[int(ws_id)], int(name)
        ws.send(P.encode_command(F.DELETE_SEGMENT_FROM_WORKSTATION, ws.ws_id, name), F.DELETE_SEGMENT_FROM_WORKSTATION)
        self._segments[name].discard(ws.ws_id)
        self._forget_segment(name)

    # ------------------------------------------------------------------ the segment storage (emulator.gks.wiss)
    def _replay(self, ws, rec: SegmentRecord, matrix: np.ndarray, clip=None, attributes: bool = True) -> None:
        """Send ``rec``'s primitives to ``ws``, moved by ``matrix`` (2x3 NDC) and clipped after it: to
        each primitive's own clipping rectangle, or to ``clip`` (INSERT SEGMENT: the current one),
        and to the workstation window.  The attributes in force at CREATE SEGMENT come first; the
        current ones are sent again after (primitives keep the attributes they were created with)."""
        if attributes:
            for fid, args in rec.initial_attributes.items():
                ws.send(P.encode_command(fid, *args), fid)
        window = ws.ws_window
        identity = np.array_equal(matrix, IDENTITY)
        for fid, payload, own_clip, _ in rec.items:
            if fid == F.MESH:                          # 3-D: moved by the workstation (emulator.gks.wiss)
                ws.send(moved_mesh(payload, matrix), fid)
                continue
            if own_clip is None:
                ws.send(payload, fid)
                continue
            rect = clip_and(own_clip if clip is None else clip, window)
            cmd = P.decode_command(payload)
            if fid in (F.POLYLINE, F.POLYMARKER, F.FILL_AREA):
                p = cmd.args[0].astype(np.float64)
                p = p if identity else transform_points(p, matrix)
                if fid == F.POLYLINE:
                    for run in clip_polyline(p, rect):
                        for i in range(0, len(run) - 1, POINTS_PER_COMMAND - 1):
                            ws.send(P.encode_points_command(fid, run[i:i + POINTS_PER_COMMAND]), fid)
                elif fid == F.POLYMARKER:
                    q = p[_rect_inside(p, rect)]
                    if len(q):
                        ws.send(P.encode_points_command(fid, q), fid)
                else:
                    q = clip_polygon(p, rect)
                    if 3 <= len(q) <= POINTS_PER_COMMAND:
                        ws.send(P.encode_points_command(fid, q), fid)
            elif fid == F.TEXT:
                x, y, text = cmd.args
                (x, y), = transform_points(np.array([[x, y]], dtype=np.float64), matrix)
                if _rect_inside(np.array([[x, y]]), rect)[0]:          # STRING precision: clipped whole
                    ws.send(P.encode_command(fid, float(x), float(y), text), fid)
            elif fid == F.CELL_ARRAY:
                px, py, qx, qy, colours = cmd.args
                (px, py), (qx, qy) = transform_points(np.array([[px, py], [qx, qy]], dtype=np.float64), matrix)
                ws.send(P.encode_command(fid, float(px), float(py), float(qx), float(qy), colours), fid)
        if attributes:
            for fid, args in self._attrs.items():
                ws.send(P.encode_command(fid, *args), fid)

    def _store_again(self, ws, rec: SegmentRecord, bake: np.ndarray, delete: bool = True) -> None:
        """Regenerate segment ``rec`` on ``ws``: delete it, create it again with its primitives moved
        by ``bake`` and clipped on the host, and give it back its segment attributes."""
        name = rec.name
        was_active = ws.active
        if delete:
            ws.send(P.encode_command(F.DELETE_SEGMENT_FROM_WORKSTATION, ws.ws_id, name),
                    F.DELETE_SEGMENT_FROM_WORKSTATION)
        if not was_active:
            ws.send(P.encode_command(F.ACTIVATE_WORKSTATION, ws.ws_id), F.ACTIVATE_WORKSTATION)
        ws.creates[ws.send(P.encode_command(F.CREATE_SEGMENT, name), F.CREATE_SEGMENT)] = name
        self._replay(ws, rec, bake)
        ws.send(P.encode_command(F.CLOSE_SEGMENT), F.CLOSE_SEGMENT)
        if not was_active:
            ws.send(P.encode_command(F.DEACTIVATE_WORKSTATION, ws.ws_id), F.DEACTIVATE_WORKSTATION)
        for fid in SEGMENT_ATTRIBUTE_FUNCTIONS:
            if fid in rec.attributes:
                ws.send(P.encode_command(fid, name, *rec.attributes[fid]), fid)

    def associate_segment_with_workstation(self, ws_id: int, name: int) -> None:
        """ASSOCIATE SEGMENT WITH WORKSTATION (ISO 7942 5.7): the segment, from the WISS, is stored on
        workstation ``ws_id`` as if it had been active when the segment was created (nothing happens
        when it is there already)."""
        self._check(F.ASSOCIATE_SEGMENT_WITH_WORKSTATION, ws_id, name)
        ws, name = self._ws[int(ws_id)], int(name)
        if ws.is_wiss or ws.ws_id in self._segments[name]:
            return
        rec = self._records[name]
        rec.baked.discard(ws.ws_id)
        self._store_again(ws, rec, IDENTITY, delete=False)
        if not np.array_equal(rec.matrix, IDENTITY):
            self._transform_on(ws, rec, rec.matrix)
        self._segments[name].add(ws.ws_id)

    def copy_segment_to_workstation(self, ws_id: int, name: int) -> None:
        """COPY SEGMENT TO WORKSTATION (ISO 7942 5.7): the segment's primitives, from the WISS, moved
        by its segment transformation and clipped, into the workstation outside any segment."""
        self._check(F.COPY_SEGMENT_TO_WORKSTATION, ws_id, name)
        ws = self._ws[int(ws_id)]
        if ws.is_wiss:
            raise GKSError(36, F.COPY_SEGMENT_TO_WORKSTATION.title,
                           "copy to a workstation with a display, not to the WISS itself")
        rec = self._records[int(name)]
        if not ws.active:                    # the workstation takes output only while active
            ws.send(P.encode_command(F.ACTIVATE_WORKSTATION, ws.ws_id), F.ACTIVATE_WORKSTATION)
        self._replay(ws, rec, rec.matrix)
        if not ws.active:
            ws.send(P.encode_command(F.DEACTIVATE_WORKSTATION, ws.ws_id), F.DEACTIVATE_WORKSTATION)

    def insert_segment(self, name: int, matrix) -> None:
        """INSERT SEGMENT (ISO 7942 5.7): the segment's primitives, from the WISS, moved by its segment
        transformation and then by ``matrix`` (2x3, NDC), into the open segment (or outside any
        segment) of every active workstation, clipped to the current clipping rectangle."""
        m = self._matrix(F.INSERT_SEGMENT.title, matrix)
        self._check(F.INSERT_SEGMENT, name, *m)
        rec = self._records[int(name)]
        outer = np.vstack([np.asarray(m).reshape(2, 3), [0, 0, 1]])
        inner = np.vstack([rec.matrix, [0, 0, 1]])
        both = (outer @ inner)[:2]
        target = self._records.get(self._open_segment) if self._open_segment is not None else None
        clip = self._clip_ndc()
        for ws in self._ws.values():
            if ws.active and not ws.is_wiss:
                self._replay(ws, rec, both, clip=clip)
        if target is not None:                      # the open segment now holds them too
            for fid, payload, own_clip, corners in rec.items:
                if fid == F.MESH:
                    target.add_mesh(moved_mesh(payload, both))
                elif own_clip is None:
                    target.add_attribute(fid, payload)
                else:
                    moved = self._moved_payload(fid, payload, both)
                    if moved is not None:
                        target.add_primitive(fid, moved[0], clip, moved[1])
            for fid, args in self._attrs.items():
                target.add_attribute(fid, P.encode_command(fid, *args))

    @staticmethod
    def _moved_payload(fid: int, payload: bytes, matrix: np.ndarray):
        cmd = P.decode_command(payload)
        if fid in (F.POLYLINE, F.POLYMARKER, F.FILL_AREA):
            p = transform_points(cmd.args[0].astype(np.float64), matrix)
            return P.encode_points_command(fid, p), p
        if fid == F.TEXT:
            x, y, text = cmd.args
            p = transform_points(np.array([[x, y]], dtype=np.float64), matrix)
            return P.encode_command(fid, float(p[0, 0]), float(p[0, 1]), text), p
        if fid == F.CELL_ARRAY:
            px, py, qx, qy, colours = cmd.args
            p = transform_points(np.array([[px, py], [qx, qy]], dtype=np.float64), matrix)
            return P.encode_command(fid, *[float(v) for v in p.reshape(-1)], colours), p
        return None

    @staticmethod
    def _matrix(fn: str, matrix) -> list[float]:
        try:
            m = np.asarray(matrix, dtype=np.float64)
        except (TypeError, ValueError):
            m = np.zeros(0)
        if m.shape != (2, 3) or not np.isfinite(m).all():
            raise GKSError(903, fn, f"the matrix must be 2 x 3 and finite (got shape {m.shape}): "
                                    "build it with evaluate_transformation_matrix")
        return [float(v) for v in m.reshape(-1)]

    def set_segment_transformation(self, name: int, matrix) -> None:
        """A 2x3 matrix in NDC (as ``evaluate_transformation_matrix`` returns).

        GKS clips after the segment transformation (ISO 7942 4.7.4): where the moved primitives
        stay inside their clipping rectangles the display processor moves the segment by its
        matrix; where they would not, the host moves and clips them and stores the segment
        again on that workstation (``emulator.gks.wiss``)."""
        self._check(F.SET_SEGMENT_TRANSFORMATION, name, *[0.0] * 6)
        m = self._matrix(F.SET_SEGMENT_TRANSFORMATION.title, matrix)
        name = int(name)
        rec = self._records.get(name)
        if rec is None or name == self._open_segment:
            self._seg_send(name, F.SET_SEGMENT_TRANSFORMATION, name, *m)
            if rec is not None:
                rec.matrix = np.asarray(m).reshape(2, 3)
            return
        rec.matrix = np.asarray(m).reshape(2, 3)
        for ws_id in sorted(self._segments[name]):
            ws = self._ws[ws_id]
            if not ws.is_wiss:
                self._transform_on(ws, rec, rec.matrix)

    def _transform_on(self, ws, rec: SegmentRecord, m: np.ndarray) -> None:
        name = rec.name
        flat = [float(v) for v in m.reshape(-1)]
        if rec.fits(m, ws.ws_window) or self._open_segment is not None:
            # inside its clipping rectangles (or a segment is open, so that this one cannot be stored
            # again now): the display processor's matrix moves it
            if ws.ws_id in rec.baked:
                self._store_again(ws, rec, IDENTITY)
                rec.baked.discard(ws.ws_id)
            ws.send(P.encode_command(F.SET_SEGMENT_TRANSFORMATION, name, *flat), F.SET_SEGMENT_TRANSFORMATION)
            return
        self._store_again(ws, rec, m)                 # moved and clipped on the host
        rec.baked.add(ws.ws_id)

    def set_visibility(self, name: int, visibility: int) -> None:
        self._check(F.SET_VISIBILITY, name, int(bool(visibility)))
        self._seg_send(int(name), F.SET_VISIBILITY, int(name), int(bool(visibility)))
        self._note_attribute(name, F.SET_VISIBILITY, int(bool(visibility)))

    def set_highlighting(self, name: int, highlighting: int) -> None:
        self._check(F.SET_HIGHLIGHTING, name, int(bool(highlighting)))
        self._seg_send(int(name), F.SET_HIGHLIGHTING, int(name), int(bool(highlighting)))
        self._note_attribute(name, F.SET_HIGHLIGHTING, int(bool(highlighting)))

    def set_segment_priority(self, name: int, priority: float) -> None:
        fn = F.SET_SEGMENT_PRIORITY.title
        self._check(F.SET_SEGMENT_PRIORITY, name, 0.0)               # 7, 120, 122 first
        priority = self._num(fn, priority, "priority")
        self._check(F.SET_SEGMENT_PRIORITY, name, priority)          # then 126
        self._seg_send(int(name), F.SET_SEGMENT_PRIORITY, int(name), priority)
        self._note_attribute(name, F.SET_SEGMENT_PRIORITY, priority)

    def set_detectability(self, name: int, detectability: int) -> None:
        self._check(F.SET_DETECTABILITY, name, int(bool(detectability)))
        self._seg_send(int(name), F.SET_DETECTABILITY, int(name), int(bool(detectability)))
        self._note_attribute(name, F.SET_DETECTABILITY, int(bool(detectability)))

    def _note_attribute(self, name, fid: int, *args) -> None:
        rec = self._records.get(int(name))
        if rec is not None:
            rec.attributes[int(fid)] = args

    def evaluate_transformation_matrix(self, fixed_point, shift, rotation: float, scale,
                                       switch: int = WC) -> np.ndarray:
        """The 2x3 NDC matrix that scales and rotates (radians) about ``fixed_point``, then shifts.

        With ``switch=WC`` the fixed point and shift are in world coordinates of the
        current normalisation transformation; with ``NDC`` in NDC."""
        fn = "EVALUATE TRANSFORMATION MATRIX"
        self._any_open(fn)
        fx, fy = (float(v) for v in fixed_point)
        dx, dy = (float(v) for v in shift)
        sx, sy = (float(v) for v in scale)
        if switch == WC:
            (fx, fy), = self._to_ndc([[fx, fy]])
            t = self._ntran[self._current]
            dx *= (t.viewport[1] - t.viewport[0]) / (t.window[1] - t.window[0])
            dy *= (t.viewport[3] - t.viewport[2]) / (t.window[3] - t.window[2])
        c, s = math.cos(rotation), math.sin(rotation)
        lin = np.array([[c, -s], [s, c]]) @ np.diag([sx, sy])
        off = np.array([fx, fy]) - lin @ np.array([fx, fy]) + np.array([dx, dy])
        return np.column_stack((lin, off))

    def accumulate_transformation_matrix(self, matrix, fixed_point, shift, rotation, scale,
                                         switch: int = WC) -> np.ndarray:
        """The given matrix followed by the one ``evaluate_transformation_matrix`` builds."""
        m2 = np.vstack([self.evaluate_transformation_matrix(fixed_point, shift, rotation, scale, switch), [0, 0, 1]])
        m1 = np.vstack([np.asarray(matrix, dtype=np.float64).reshape(2, 3), [0, 0, 1]])
        return (m2 @ m1)[:2]
