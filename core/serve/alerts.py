"""Alerts of `traffic3d serve --alerts ALERTS.yaml`: a rule per event type sends a webhook.

    rules:
      - name: crashes
        event_types: [vehicle_collision]
        min_score: 0.5
        hours: [7, 19]                  # local hours of the event's time, [from, to)
        zone_m: [[0, 0], [20, 0], [20, 15], [0, 15]]   # road metres: one of its vehicles inside
        webhook: http://127.0.0.1:9000/hook

Each matching event is POSTed as its JSON (with `rule` and `event_time`, and unless the rule says
`still: false`, `still_jpeg_base64`: its middle frame with the page's overlays) once; the page lists
what was sent and the receiver's answer. A receiver that fails is recorded, never retried in a
loop that could stop the feed.
"""

import base64
import json
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Sequence
from datetime import datetime, timedelta
from pathlib import Path

import cv2
import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from traffic3d.core.errors import ConfigError, Traffic3dError, validation_line
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.runtime.manifest import RunStatus, read_manifest
from traffic3d.core.serve.jsonl_tail import JsonlTail

POST_TIMEOUT_S = 5.0
ENDED_CHECK_S = 1.0  # how often a watcher looks whether its run has ended


class Rule(BaseModel):
    """One alert rule: the event types, least score, hours of the day and road zone that fire it, and the
    webhook it is posted to."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(min_length=1)
    event_types: list[str] = Field(default_factory=list, description="empty: every type")
    min_score: float = Field(0.0, ge=0, le=1)
    hours: tuple[int, int] | None = Field(None, description="[from, to) local hours; None: all day")
    zone_m: list[tuple[float, float]] | None = Field(
        None, min_length=3, description="a road polygon (metres): a vehicle of the event must be inside"
    )
    webhook: str = Field(pattern=r"^https?://")
    still: bool = Field(
        True, description="send the event's still with it: its middle frame with the page's overlays (JPEG)"
    )


class AlertsFile(BaseModel):
    """An alerts file: its rules."""

    model_config = ConfigDict(extra="forbid")
    rules: list[Rule] = Field(min_length=1)


def read_alerts(path: Path) -> AlertsFile:
    """The alerts file at `path`; what is wrong is named with the file and the key, in one line."""
    try:
        return AlertsFile.model_validate(yaml.safe_load(read_text(path, "alerts", ConfigError)))
    except yaml.YAMLError as exc:
        raise ConfigError(f"alerts file {path}: malformed YAML: {str(exc).splitlines()[0]}") from None
    except ValidationError as exc:
        raise ConfigError(f"alerts file {path}: {validation_line(exc)}") from None


def inside(polygon: list[tuple[float, float]], point: tuple[float, float]) -> bool:
    """Whether a road point lies in a polygon (its edge counts)."""
    return cv2.pointPolygonTest(np.array(polygon, np.float32), (float(point[0]), float(point[1])), False) >= 0


def matches(rule: Rule, event: dict, at: datetime, positions: Sequence[tuple[float, float]] = ()) -> bool:
    """Whether an event fires a rule: its type, score, the hour it happened at, and whether any of its
    vehicles' road positions lie in the rule's zone."""
    if rule.event_types and event["event_type"] not in rule.event_types:
        return False
    if event["score"] < rule.min_score:
        return False
    if rule.hours is not None:
        start, end = rule.hours
        inside_hours = start <= at.hour < end if start <= end else (at.hour >= start or at.hour < end)
        if not inside_hours:
            return False
    return rule.zone_m is None or any(inside(rule.zone_m, p) for p in positions)


class AlertWatcher:
    """Follows a run's events.jsonl in a thread and sends the alerts its rules ask for, until the
    run has ended and its last events are sent."""

    def __init__(
        self,
        run_dir: Path,
        alerts: AlertsFile,
        started_at: datetime,
        poll_s: float = 0.1,
        positions=None,
        picture=None,
        context: dict | None = None,
    ):
        """`positions(event)` gives the road points of the event's vehicles (for zones);
        `picture(frame)` the JPEG of a frame with its overlays (the event's still); `context`
        goes into every alert sent (an archive's `camera` and `run_id`)."""
        self.positions: Callable[[dict], list[tuple[float, float]]] = positions or (lambda event: [])
        self.picture: Callable[[int], bytes] | None = picture
        self.context = dict(context or {})
        self.path = Path(run_dir) / "events.jsonl"
        self.rules = alerts.rules
        self.started_at = started_at.astimezone()
        self.poll_s = poll_s
        self.sent: list[dict] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._follow, daemon=True, name="traffic3d-alerts")

    def start(self) -> "AlertWatcher":
        """Start following the events in a background thread."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop following, waiting for the thread (and a post in flight)."""
        self._stop.set()
        self._thread.join(timeout=2 * self.poll_s + POST_TIMEOUT_S)

    def _follow(self) -> None:
        """Send the events as they are written; once the run has ended and its last events are
        sent, stop (a page over an archive watches every camera's day, and would otherwise keep
        polling each finished day for as long as it is up)."""
        tail = JsonlTail(self.path)
        checked_s = time.monotonic()
        while not self._stop.is_set():
            for event in tail.new_records():
                self._consider(event)
            if time.monotonic() - checked_s >= ENDED_CHECK_S:
                checked_s = time.monotonic()
                if self._run_ended():
                    for event in tail.new_records():  # what it wrote as it ended
                        self._consider(event)
                    return
            time.sleep(self.poll_s)

    def _run_ended(self) -> bool:
        try:
            return read_manifest(self.path.parent).status != RunStatus.RUNNING
        except Traffic3dError:
            return False  # being written this instant, or not yet there

    def _consider(self, event: dict) -> None:
        at = self.started_at + timedelta(seconds=event.get("start_s") or 0.0)
        points = self.positions(event) if any(r.zone_m for r in self.rules) else []
        still: bytes | None = None
        for rule in self.rules:
            if matches(rule, event, at, points):
                if rule.still and still is None and self.picture is not None:
                    still = self.picture((event["start_frame"] + event["end_frame"]) // 2)
                status = self._post(rule, {**self.context, **event}, at, still if rule.still else None)
                self.sent.append({"rule": rule.name, "event": event, "status": status})

    @staticmethod
    def _post(rule: Rule, event: dict, at: datetime, still: bytes | None) -> str:
        body = {"rule": rule.name, "event_time": at.isoformat(), **event}
        if still:  # the picture travels with the alert: its receiver need not reach this server
            body["still_jpeg_base64"] = base64.b64encode(still).decode("ascii")
        data = json.dumps(body).encode()
        request = urllib.request.Request(
            rule.webhook, data, {"Content-Type": "application/json"}, method="POST"
        )
        try:
            with urllib.request.urlopen(request, timeout=POST_TIMEOUT_S) as answer:
                return f"sent ({answer.status})"
        except (urllib.error.URLError, OSError) as exc:
            return f"failed ({getattr(exc, 'reason', exc)})"
