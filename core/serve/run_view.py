"""A run directory as the page sees it: its manifest, its records by frame, its video frames
with the overlays `render` draws, and its events as they are written.

A live run's logs grow: the view reads what they gained when the manifest's committed frame
moves (at most every `RELOAD_S`). Its records are looked up by frame through an index of each
log's batches (`core/runtime/log_index.py`), decoded only when asked for, so a look costs what
the run appended since the last one and memory does not grow with the run. Events are read from
`events.jsonl`, which the run appends as events happen, so the page sees an event as soon as it
is decided.
"""

import os
import threading
import time
from collections import defaultdict
from pathlib import Path
from typing import TypeVar

import cv2
import numpy as np

from traffic3d.core.calibration.overlay import draw_homography_overlay, draw_overlay
from traffic3d.core.errors import Traffic3dError
from traffic3d.core.formats.homography_yaml import load_homography
from traffic3d.core.geometry.camera import Camera
from traffic3d.core.geometry.homography import Homography
from traffic3d.core.runtime.log_index import FrameIndexedLog
from traffic3d.core.runtime.manifest import MANIFEST, Manifest, RunStatus, read_manifest
from traffic3d.core.runtime.run_logs import log_path
from traffic3d.core.runtime.stages import FRAMES_LOG, PROJECTOR, TRACKER
from traffic3d.core.serve.jsonl_tail import JsonlTail
from traffic3d.core.sources.pictures import RunPictures
from traffic3d.core.tools.render import draw_overlays, run_camera
from traffic3d.schemas import FrameMeta, GroundState, Record, Track

RELOAD_S = 0.5
SILENT_S = 10.0  # a running run that writes nothing this long (and 3 commits' time) is said to be silent
TRAIL_S = 4.0
JPEG_QUALITY = 80
JPEG_CACHE = 64  # drawn frames kept

R = TypeVar("R", bound=Record)
GRID_RANGE_M = 150.0  # the operator's grid: the road where the traffic is, in lines 5 m apart


class RunView:
    """What the page shows of one run, read as it grows: its manifest, its logs by frame through an index
    (`FrameIndexedLog`), and its events as they are appended."""

    def __init__(self, run_dir: Path):
        self.run_dir = Path(run_dir)
        self._lock = threading.Lock()
        self._loaded_through: int | None = -2
        self._checked_s = 0.0
        self.manifest: Manifest = read_manifest(self.run_dir)
        self.tracks = FrameIndexedLog(log_path(self.run_dir, TRACKER.log), Track)
        self.ground = FrameIndexedLog(
            log_path(self.run_dir, PROJECTOR.log), GroundState, extent_of=("x_m", "y_m")
        )
        self.frames = FrameIndexedLog(log_path(self.run_dir, FRAMES_LOG), FrameMeta)  # the view's state
        self.camera: Camera | None
        try:
            self.camera = run_camera(self.run_dir)
        except (Traffic3dError, OSError, KeyError, TypeError):
            self.camera = None  # no 3D boxes, the rest is drawn
        self.homography = _run_homography(self.manifest.config)  # a homography run's grid
        source = self.manifest.source
        size = (source.width_px, source.height_px) if source else (640, 360)
        self.pictures = RunPictures(self.run_dir, self.manifest.config.get("source", {}), size)
        self._jpegs: dict[tuple, bytes] = {}
        self._events_tail = JsonlTail(self.run_dir / "events.jsonl")
        self._events: list[dict] = []
        self._events_lock = threading.Lock()

    # -- records ------------------------------------------------------------------------------

    def refresh(self) -> None:
        """Reload the logs if the run committed more frames since the last look."""
        now = time.monotonic()
        with self._lock:
            if now - self._checked_s < RELOAD_S:
                return
            self._checked_s = now
            try:
                manifest = read_manifest(self.run_dir)
            except Traffic3dError:
                return  # being written this instant: the next look reads it
            if manifest.committed_frame == self._loaded_through and manifest.status == self.manifest.status:
                return
            self.manifest = manifest
            for log in (self.tracks, self.ground, self.frames):
                log.update()
            self._loaded_through = manifest.committed_frame

    @property
    def live(self) -> bool:
        """Whether the run is still running."""
        return self.manifest.status == RunStatus.RUNNING

    def summary(self) -> dict:
        """The run's summary for the page: its status (and whether a running run has gone silent),
        source, frames, what its pictures come from, its events so far and the latest of them, and
        where its vehicles have been on the road."""
        self.refresh()
        source = self.manifest.source
        return {
            "run_dir": self.run_dir.name,
            "status": str(self.manifest.status),
            **self._silence(),
            "frames": self.manifest.frames,
            "committed_frame": self.manifest.committed_frame,
            "fps": source.fps if source else None,
            "width_px": source.width_px if source else None,
            "height_px": source.height_px if source else None,
            "source": source.description if source else None,
            "pictures": self.pictures.available,
            "events": len(events := self.events()),
            "latest_event": _brief(events[-1]) if events else None,
            "road_extent_m": self.road_extent_m(),
        }

    def _silence(self) -> dict:
        """How long a running run has not written its manifest, and whether that is longer than
        its commits can explain (`silent`: the source stalled, or the run died without a word;
        a killed run's manifest says `running` for ever)."""
        if self.manifest.status != RunStatus.RUNNING:
            return {"last_written_s_ago": None, "silent": False}
        try:
            ago = max(0.0, time.time() - os.stat(self.run_dir / MANIFEST).st_mtime)
        except OSError:
            return {"last_written_s_ago": None, "silent": False}
        fps = self.manifest.source.fps if self.manifest.source else 10.0
        batch = int(self.manifest.config.get("output", {}).get("batch_frames", 32))
        return {"last_written_s_ago": round(ago, 1), "silent": ago > max(SILENT_S, 3 * batch / fps)}

    def road_extent_m(self) -> dict[str, list[float]] | None:
        """Where the run's vehicles have been on the road so far: {"x_m": [lowest, highest],
        "y_m": [...]} (None before the first road position), for the page's map to span."""
        extent = self.ground.extent()
        if "x_m" not in extent or "y_m" not in extent:
            return None
        return {name: [round(lo, 2), round(hi, 2)] for name, (lo, hi) in extent.items()}

    def ground_at(self, frame: int) -> dict:
        """The vehicles on the road at a frame (with their footprints where a 3D box was fitted), with
        their trails over the last TRAIL_S, and whether the camera had left its calibrated view then
        (no road positions: `view_guard`)."""
        self.refresh()
        fps = self.manifest.source.fps if self.manifest.source else 10.0
        span = max(1, int(TRAIL_S * fps))
        trails: dict[int, list] = defaultdict(list)
        for f in range(max(0, frame - span), frame + 1):
            for s in self.ground.get(f, []):
                if s.valid:
                    x, y = s.position_m
                    trails[s.track_id].append([round(x, 2), round(y, 2)])
        now = [
            {
                "track_id": s.track_id,
                "x_m": s.x_m,
                "y_m": s.y_m,
                "vx_mps": s.vx_mps,
                "vy_mps": s.vy_mps,
                "speed_kmh": None if s.speed_mps is None else round(s.speed_mps * 3.6, 1),
                "footprint_m": None
                if s.footprint_m is None
                else [[round(x, 2), round(y, 2)] for x, y in s.footprint_m],
            }
            for s in self.ground.get(frame, [])
            if s.valid
        ]
        meta = next(iter(self.frames.get(frame, [])), None)
        return {
            "frame": frame,
            "vehicles": now,
            "trails": {str(k): v for k, v in trails.items()},
            "camera_moved": None if meta is None else meta.camera_moved,
            "view_zoom": None if meta is None else meta.view_zoom,
        }

    def positions(self, event: dict) -> list[tuple[float, float]]:
        """Where the event's vehicles were on the road, over its frames."""
        self.refresh()
        ids = set(event["track_ids"])
        return [
            s.position_m
            for f in range(event["start_frame"], event["end_frame"] + 1)
            for s in self.ground.get(f, [])
            if s.valid and s.track_id in ids
        ]

    def events(self) -> list[dict]:
        """The run's events so far: the lines its events.jsonl gained since the last call are read,
        the rest kept (all again when the file was written anew, by a resume)."""
        with self._events_lock:
            restarts = self._events_tail.restarts
            new = self._events_tail.new_records()
            if self._events_tail.restarts != restarts:
                self._events = []
            self._events.extend(new)
            return list(self._events)

    # -- pictures -----------------------------------------------------------------------------

    def frame_jpeg(self, frame: int, grid: bool = False) -> bytes:
        """The frame with its boxes, ids, speeds, 3D boxes and the events under way, and with
        `grid` the road's metre grid and horizon from the run's camera (`calibrate --show`'s,
        over the near road); kept for the frames asked for last, until the run's records or
        events change."""
        self.refresh()
        events = self.events()
        key = (frame, self._loaded_through, len(events), grid)
        with self._lock:
            if key in self._jpegs:
                return self._jpegs[key]
        data = self._draw(frame, events, grid)
        with self._lock:
            self._jpegs[key] = data
            while len(self._jpegs) > JPEG_CACHE:
                self._jpegs.pop(next(iter(self._jpegs)))
        return data

    def _draw(self, frame: int, events: list[dict], grid: bool = False) -> bytes:
        image, frame = self._picture(frame)
        states = self.ground.get(frame, [])
        active = [_Event(e) for e in events if e["start_frame"] <= frame <= e["end_frame"]]
        crashing = {t for e in active if e.event_type == "vehicle_collision" for t in e.track_ids}
        draw_overlays(image, self.camera, self.tracks.get(frame, []), states, active, crashing)
        if grid and self.camera is not None:
            image = draw_overlay(self.camera, image, {}, [], None, GRID_RANGE_M)
        elif grid and self.homography is not None:
            image = draw_homography_overlay(self.homography, image, [], GRID_RANGE_M)
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        return data.tobytes() if ok else b""

    def _picture(self, frame: int) -> tuple[np.ndarray, int]:
        """The picture of a frame (`RunPictures`: the video's own frame, an image folder's file, or
        a live run's nearest still), and the frame it is of; grey where there is none."""
        found = self.pictures.picture(frame)
        if found is not None:
            return found
        w, h = self.pictures.size
        return np.full((h, w, 3), 40, np.uint8), frame


def _brief(event: dict) -> dict:
    """What a camera's tile says of an event: its type, vehicles, when it began and its score."""
    return {key: event.get(key) for key in ("event_type", "track_ids", "start_frame", "start_s", "score")}


def _run_homography(config: dict) -> Homography | None:
    """The homography a `homography` projector ran with (its file, as the manifest resolved
    it), or None: no other projector has one, and a file gone since gives no grid."""
    projector = config.get("projector") or {}
    path = (
        (projector.get("homography") or {}).get("homography")
        if projector.get("plugin") == "homography"
        else None
    )
    if not path:
        return None
    try:
        return load_homography(Path(path))[0]
    except Traffic3dError:
        return None


class _Event:
    """What the overlay needs of an event line."""

    def __init__(self, data: dict):
        self.event_type = data["event_type"]
        self.track_ids = data["track_ids"]


class _NoCamera:
    """Draws no 3D box: every projection is behind the camera."""

    def project(self, points):
        return np.zeros((len(points), 2)), np.zeros(len(points), bool)
