"""One camera's chain, as a Ray actor runs it: a run into its folder of the archive, or, when
the folder already holds an unfinished run (the actor died and Ray restarted it), that run
resumed after its last committed frame: nothing lost, nothing repeated. A completed run is not
run again. A live source cannot be resumed; its next part starts in `run-2`, `run-3`, ..."""

from pathlib import Path

from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.manifest import MANIFEST, Manifest, RunStatus, read_manifest
from traffic3d.core.runtime.runner import resume, run


def summary(name: str, run_dir: Path, manifest: Manifest) -> dict:
    """One camera's state for the fleet manifest: its run's status, frames, fps and latency percentiles."""
    runtime = manifest.runtime
    return {
        "camera": name,
        "run_dir": str(run_dir),
        "status": str(manifest.status),
        "frames": manifest.frames,
        "seconds": round(manifest.seconds, 3),
        "fps": round(manifest.frames / manifest.seconds, 2) if manifest.seconds else None,
        "latency_p50_s": runtime.get("latency_p50_s"),
        "latency_p95_s": runtime.get("latency_p95_s"),
        "dropped_frames": runtime.get("dropped_frames"),
        "view_changes": runtime.get("view_change_count", 0),  # the camera left or regained its view
    }


class CameraRun:
    """One camera's chain as a Ray actor, run into its run directory. When Ray restarts it, a file source's
    run resumes after its last committed frame, and a live source's goes on in a new part (`run-2`, ...)."""

    def __init__(self, name: str, config: str, overrides: list[str], run_dir: str):
        self.name = name
        self.config = Path(config)
        self.overrides = list(overrides)
        self.run_dir = Path(run_dir)

    def run(self) -> dict:
        """Run the camera's chain to its end (resuming or continuing what a dead actor left) and return its
        summary."""
        run_dir = self.run_dir
        if (run_dir / MANIFEST).is_file():
            manifest = read_manifest(run_dir)
            if manifest.status == RunStatus.COMPLETED:
                return summary(self.name, run_dir, manifest)
            if manifest.source is None or not manifest.source.live:
                return summary(self.name, run_dir, resume(run_dir))
            run_dir = self._next_part()
        loaded = load_config(self.config, [*self.overrides, f"output.dir={run_dir.resolve()}"])
        # a folder without a manifest holds nothing to keep (the actor died before writing one)
        return summary(self.name, run_dir, run(loaded, run_dir, force=True, quiet=True))

    def _next_part(self) -> Path:
        for k in range(2, 10_000):
            candidate = self.run_dir.with_name(f"{self.run_dir.name}-{k}")
            if not (candidate / MANIFEST).is_file():
                return candidate
        raise ConfigError(f"{self.run_dir}: too many parts")
