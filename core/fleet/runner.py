"""`traffic3d fleet FLEET.yaml`: every camera's chain as a Ray actor, on this machine or a
cluster.

Each camera is one actor (`camera_run.py`) reserving `cpus_per_camera`; Ray restarts an actor
that dies up to `max_restarts` times and retries its run, which then resumes. Frames never
enter Ray's object store: each actor reads its own source and writes its own run directory,
so only summaries travel. Progress comes from the runs' manifests on disk, once a second; the
fleet manifest `<archive>/fleet.json` holds each camera's state, counts, fps and latency
percentiles.
"""

import json
import sys
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from traffic3d.core.errors import ConfigError, Traffic3dError
from traffic3d.core.fleet.camera_run import CameraRun
from traffic3d.core.fleet.fleet_file import read_fleet
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.stages import DETECTOR

OBJECT_STORE_BYTES = 200 * 1024 * 1024  # summaries only: frames stay in the actors


def ray_module():
    """Ray, the `fleet` extra's engine."""
    try:
        import ray
    except ImportError:
        raise ConfigError("traffic3d fleet needs Ray: pip install -e '.[fleet]'") from None
    return ray


@dataclass
class Fleet:
    """A started fleet: its actors and their pending runs."""

    archive: Path
    run_dirs: dict[str, Path]
    actors: dict[str, object]
    pending: dict[str, object]
    started_ray: bool
    pools: list = field(default_factory=list)  # shared detector actors, held for the fleet's life
    results: dict[str, dict] = field(default_factory=dict)
    started_s: float = field(default_factory=time.perf_counter)

    def progress_line(self) -> str:
        """One line of each camera's frames and status, from the runs' manifests."""
        parts = []
        for name, run_dir in self.run_dirs.items():
            try:
                manifest = read_manifest(run_dir)
                parts.append(f"{name} {manifest.frames} ({manifest.status})")
            except Traffic3dError:
                parts.append(f"{name} starting")
        return "fleet: " + ", ".join(parts)

    def wait(self, quiet: bool = False, poll_s: float = 1.0) -> dict:
        """Wait for every camera's run to end, printing progress every `poll_s` unless `quiet`; write and
        return the fleet manifest."""
        ray = ray_module()
        by_ref = {ref: name for name, ref in self.pending.items()}
        while by_ref:
            done, _ = ray.wait(list(by_ref), num_returns=len(by_ref), timeout=poll_s)
            for ref in done:
                name = by_ref.pop(ref)
                self.results[name] = self._result(ray, name, ref)
                ray.kill(self.actors[name], no_restart=True)  # its CPUs go to the cameras waiting
            if not quiet:
                print(self.progress_line(), file=sys.stderr, flush=True)
        fleet = {
            "archive": str(self.archive),
            "seconds": round(time.perf_counter() - self.started_s, 2),
            "cameras": self.results,
            "total_frames": sum(r.get("frames") or 0 for r in self.results.values()),
        }
        (self.archive / "fleet.json").write_text(json.dumps(fleet, indent=2))
        if self.started_ray:
            ray.shutdown()
        return fleet

    def _result(self, ray, name: str, ref) -> dict:
        try:
            return ray.get(ref)
        except ray.exceptions.RayTaskError as exc:
            cause = exc.cause if isinstance(getattr(exc, "cause", None), Exception) else exc
            reason = str(cause).splitlines()[0] if str(cause) else type(cause).__name__
            return {"camera": name, "status": "failed", "error": reason}
        except ray.exceptions.RayActorError as exc:
            return {"camera": name, "status": "failed", "error": f"the actor died past its restarts: {exc}"}


def start_fleet(path: Path, address: str | None = None) -> Fleet:
    """Start every camera of the fleet file as a Ray actor (starting a local Ray unless one runs or `address`
    is given) and return the started fleet, without waiting for it."""
    fleet_file, cameras = read_fleet(path)
    ray = ray_module()
    started = not ray.is_initialized()
    if started:
        engine = fleet_file.engine
        ray.init(
            address=address or engine.address,
            num_cpus=None if (address or engine.address) else engine.local_cpus,
            object_store_memory=None if (address or engine.address) else OBJECT_STORE_BYTES,
            include_dashboard=False,
            logging_level="ERROR",
            log_to_driver=False,
        )
    engine = fleet_file.engine
    actor_class = ray.remote(CameraRun).options(
        num_cpus=engine.cpus_per_camera,
        max_restarts=engine.max_restarts,
        max_task_retries=engine.max_restarts,
    )
    day = datetime.now(UTC).date().isoformat()
    archive = Path(fleet_file.archive)
    archive.mkdir(parents=True, exist_ok=True)
    run_dirs, actors, pending = {}, {}, {}
    pools = _detector_pools(ray, fleet_file, cameras)
    for camera in cameras:
        config = camera.config or fleet_file.base
        run_dir = archive / camera.name / day / "run"  # an earlier fleet's run of today is continued
        run_dirs[camera.name] = run_dir
        actors[camera.name] = actor_class.remote(camera.name, str(config), camera.set, str(run_dir))
        pending[camera.name] = actors[camera.name].run.remote()
    return Fleet(archive, run_dirs, actors, pending, started, pools=pools)


def _detector_pools(ray, fleet_file, cameras) -> list:
    """Every camera's config, validated before anything starts; the shared detector pools
    (`ray_pool`) they name, created here so that they outlive any one camera."""
    from traffic3d.core.fleet.detector_pool import ensure_pool

    pools: list = []
    seen: set[str] = set()
    for camera in cameras:
        loaded = load_config(camera.config or fleet_file.base, camera.set)
        for chosen in loaded.for_stage(DETECTOR):
            if chosen.spec.name != "ray_pool":
                continue
            pool = getattr(chosen.settings, "pool")  # noqa: B009 - a ray_pool setting
            if pool not in seen:
                seen.add(pool)
                pools += ensure_pool(ray, chosen.settings)
    return pools


def run_fleet(path: Path, address: str | None = None, quiet: bool = False) -> dict:
    """Run a fleet to its end, printing its progress unless `quiet`; returns the fleet manifest."""
    return start_fleet(path, address).wait(quiet)
