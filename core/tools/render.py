"""`traffic3d render RUN_DIR -o OUT.mp4 [--frames A:B]`: a run drawn over its video, with a
bird's-eye view of the road beside it.

Left: boxes and track ids, each vehicle's footprint on the road and a box raised above it (the
3D box, at a nominal height where none was measured), its ground speed in km/h, and the labels
of the events in progress. Right: the road plane in metres, north up: trajectories of the last
`trail_s`, each vehicle's footprint and its constant-velocity prediction `predict_s` ahead, and
vehicles of a collision event shaded red while it lasts. A frame whose camera had left its
calibrated view (the view guard) says so in red at its foot: its road is empty for that reason.
"""

import math
from collections import defaultdict, deque
from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.errors import ConfigError, SourceError
from traffic3d.core.formats.camera_yaml import RUN_CAMERA, load_camera
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.run_logs import read_log, read_log_window
from traffic3d.core.runtime.stages import EVENTS, FRAMES_LOG, PROJECTOR, TRACKER
from traffic3d.core.sources.pictures import RunPictures
from traffic3d.schemas import Event, FrameMeta, GroundState, Track, TrackState
from traffic3d.schemas.arrow import from_table

BEV_PX = 480
MOVED_BANNER = "camera moved from its calibrated view: road positions withheld"
NOMINAL_HEIGHT_M = 1.5
PALETTE = [
    (230, 160, 40),
    (60, 200, 60),
    (40, 140, 240),
    (200, 80, 200),
    (60, 200, 220),
    (240, 240, 80),
    (120, 120, 255),
]


def parse_span(text: str | None, frames: int) -> tuple[int, int]:
    """The frames A:B of `--frames` (either end may be left out), within the run's frames."""
    if not text:
        return 0, frames
    try:
        a, b = text.split(":")
        start, end = int(a or 0), int(b) if b else frames
    except ValueError:
        raise ConfigError(f"--frames {text!r}: expected A:B (frame numbers, B exclusive)") from None
    if not 0 <= start < end:
        raise ConfigError(f"--frames {text!r}: needs 0 <= A < B")
    if start >= frames:
        raise ConfigError(f"--frames {text!r}: the run has {frames} frames (0:{frames})")
    return start, min(end, frames)


def run_camera(run_dir: Path) -> Camera | None:
    """The camera the run's projector left in its folder (`camera.yaml`); None where it left
    none (a homography knows no 3D box): the rest is drawn without 3D boxes."""
    path = Path(run_dir) / RUN_CAMERA
    return load_camera(path) if path.is_file() else None


def _by_frame(records) -> dict[int, list]:
    out = defaultdict(list)
    for r in records:
        out[r.frame].append(r)
    return out


def _colour(track_id: int) -> tuple[int, int, int]:
    return PALETTE[track_id % len(PALETTE)]


class BirdsEye:
    """Metres to panel pixels, fitted to the road the vehicles drawn covered (around the origin
    when none has a valid road position)."""

    def __init__(self, states: list[GroundState], size: int):
        pts = np.array([(s.x_m, s.y_m) for s in states if s.valid]).reshape(-1, 2)
        if not len(pts):
            pts = np.zeros((1, 2))
        lo, hi = pts.min(axis=0) - 8, pts.max(axis=0) + 8
        self.centre = (lo + hi) / 2
        self.scale = (size - 20) / max(float((hi - lo).max()), 10.0)
        self.size = size

    def px(self, xy) -> tuple[int, int]:
        """The panel pixel of a road point."""
        x, y = (np.asarray(xy) - self.centre) * self.scale
        return int(self.size / 2 + x), int(self.size / 2 - y)

    def background(self) -> np.ndarray:
        """The empty panel with its 10 m grid."""
        panel = np.full((self.size, self.size, 3), 30, np.uint8)
        step = 10.0
        span = self.size / self.scale / 2
        for k in np.arange(math.floor((self.centre[0] - span) / step) * step, self.centre[0] + span, step):
            cv2.line(
                panel,
                self.px((k, self.centre[1] - span)),
                self.px((k, self.centre[1] + span)),
                (60, 60, 60),
                1,
            )
        for k in np.arange(math.floor((self.centre[1] - span) / step) * step, self.centre[1] + span, step):
            cv2.line(
                panel,
                self.px((self.centre[0] - span, k)),
                self.px((self.centre[0] + span, k)),
                (60, 60, 60),
                1,
            )
        cv2.putText(
            panel, "bird's-eye view, 10 m grid", (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (200, 200, 200), 1
        )
        return panel


def render_run(
    run_dir: Path, out: Path, span: str | None = None, trail_s: float = 4.0, predict_s: float = 1.0
) -> int:
    """Draw a run over its video (boxes, 3D boxes, speeds, event labels and a bird's-eye view) into a video
    file, reading only the frames it draws; returns how many frames were drawn."""
    manifest = read_manifest(run_dir)
    source = manifest.config.get("source", {})
    if source.get("kind") not in ("video", "images") or manifest.source is None:
        raise ConfigError(f"{run_dir}: render needs a run over a video file or image folder")
    camera = run_camera(run_dir)
    start, end = parse_span(span, manifest.frames)

    def window(name: str, model):  # the frames drawn, read a batch at a time (a slice of a long run)
        return from_table(model, read_log_window(run_dir, name, model, manifest, start, end))

    tracks = _by_frame(window(TRACKER.log, Track))
    ground_list = window(PROJECTOR.log, GroundState)
    ground = _by_frame(ground_list)
    events = from_table(Event, read_log(run_dir, EVENTS.log, Event, manifest))
    moved = {m.frame for m in window(FRAMES_LOG, FrameMeta) if m.camera_moved}
    fps = manifest.source.fps
    width, height = manifest.source.width_px, manifest.source.height_px
    pictures = RunPictures(run_dir, source, (width, height))
    if pictures.available not in ("video", "images"):
        raise SourceError(f"{source['kind']} {source['path']} of run {run_dir} cannot be opened")
    bev = BirdsEye(ground_list, BEV_PX)
    panel_base = bev.background()
    scale = BEV_PX / height
    writer = cv2.VideoWriter(
        str(out), cv2.VideoWriter.fourcc(*"mp4v"), fps, (width + round(BEV_PX / scale), height)
    )
    if not writer.isOpened():
        raise SourceError(f"-o {out}: cannot be written as an MP4 video (no such folder, or not writable)")
    trails: dict[int, deque] = defaultdict(lambda: deque(maxlen=round(trail_s * fps)))
    written = 0
    for f in range(start, end):
        found = pictures.picture(f)
        if found is None:
            break
        image = found[0]
        states = [s for s in ground.get(f, []) if s.valid]
        active = [e for e in events if e.start_frame <= f <= max(e.end_frame, e.frame)]
        crashing = {t for e in active if e.event_type == "vehicle_collision" for t in e.track_ids}
        draw_overlays(image, camera, tracks.get(f, []), states, active, crashing)
        if f in moved:  # the view guard: no road position for this frame, and why
            cv2.putText(
                image,
                MOVED_BANNER,
                (8, height - 12),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                (40, 40, 255),
                1,
                cv2.LINE_AA,
            )
        panel = panel_base.copy()
        for s in states:
            trails[s.track_id].append(s.position_m)
        _draw_bev(panel, bev, states, trails, crashing, predict_s)
        panel = cv2.resize(panel, (round(BEV_PX / scale), height))
        writer.write(np.hstack([image, panel]))
        written += 1
    writer.release()
    pictures.close()
    if written == 0:
        raise SourceError(f"{run_dir}: no frame of {source['path']} in {start}:{end} could be read to draw")
    if not out.is_file() or out.stat().st_size == 0:
        raise SourceError(f"-o {out}: the video was not written (a full disk?)")
    return written


def draw_overlays(image, camera: Camera | None, tracks, states, active, crashing) -> None:
    """Boxes, ids, km/h, 3D boxes (when there is a camera to draw them with) and the events
    under way, drawn into `image`."""
    by_id = {s.track_id: s for s in states}
    for t in tracks:
        if t.state is TrackState.TENTATIVE:
            continue
        colour = (0, 0, 255) if t.track_id in crashing else _colour(t.track_id)
        x1, y1, x2, y2 = (int(v) for v in t.box_px)
        cv2.rectangle(image, (x1, y1), (x2, y2), colour, 1)
        s = by_id.get(t.track_id)
        label = f"#{t.track_id}"
        if s is not None and s.speed_mps is not None:
            label += f" {s.speed_mps * 3.6:.0f} km/h"
        cv2.putText(
            image, label, (x1, max(12, y1 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA
        )
        if camera is not None and s is not None and s.footprint_m is not None:
            foot = np.array(s.footprint_m)
            corners = np.vstack(
                [np.column_stack([foot, np.zeros(4)]), np.column_stack([foot, np.full(4, NOMINAL_HEIGHT_M)])]
            )
            pix, ok = camera.project(corners)
            if ok.all():
                p = np.round(pix).astype(np.int32)
                for a, b in [
                    (0, 1),
                    (1, 2),
                    (2, 3),
                    (3, 0),
                    (4, 5),
                    (5, 6),
                    (6, 7),
                    (7, 4),
                    (0, 4),
                    (1, 5),
                    (2, 6),
                    (3, 7),
                ]:
                    cv2.line(image, tuple(p[a]), tuple(p[b]), colour, 1, cv2.LINE_AA)
    for i, e in enumerate(active):
        text = f"{e.event_type.replace('vehicle_', '')} #{'+'.join(map(str, e.track_ids))}"
        cv2.putText(
            image,
            text,
            (10, 22 + 20 * i),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.6,
            (0, 0, 255) if "collision" in e.event_type else (0, 255, 255),
            2,
            cv2.LINE_AA,
        )


def _draw_bev(panel, bev: BirdsEye, states, trails, crashing, predict_s: float) -> None:
    for track_id, trail in trails.items():
        if len(trail) > 1:
            cv2.polylines(
                panel,
                [np.array([bev.px(p) for p in trail], np.int32)],
                False,
                _colour(track_id),
                1,
                cv2.LINE_AA,
            )
    for s in states:
        colour = (0, 0, 255) if s.track_id in crashing else _colour(s.track_id)
        foot = np.array(s.footprint_m) if s.footprint_m is not None else np.array([[s.x_m, s.y_m]])
        pts = np.array([bev.px(p) for p in foot], np.int32)
        if len(pts) >= 3:
            cv2.fillConvexPoly(panel, pts, colour)
        else:
            cv2.circle(panel, tuple(pts[0]), 3, colour, -1)
        if s.vx_mps is not None:
            ahead = foot + np.array([s.vx_mps, s.vy_mps]) * predict_s
            ahead_px = np.array([bev.px(p) for p in ahead], np.int32)
            if len(ahead_px) >= 3:
                cv2.polylines(panel, [ahead_px], True, colour, 1, cv2.LINE_AA)
            cv2.line(
                panel,
                bev.px((s.x_m, s.y_m)),
                bev.px((s.x_m + s.vx_mps * predict_s, s.y_m + s.vy_mps * predict_s)),
                colour,
                1,
            )
