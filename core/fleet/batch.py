"""Batch runs over an archive's worth of inputs, one run directory each, locally in turn or as
Ray tasks (`--engine ray`):

    traffic3d run CONFIG --inputs 'videos/*.mp4' -o OUT      # OUT/<video stem>, source.path set
    traffic3d rerun ARCHIVE --from events --set ... -o OUT   # OUT/<run id> for every completed run

One input or run that fails (a damaged video, a damaged log) does not stop the batch: its result
says `failed` with the error's one line, and the others run. Ctrl-C or SIGTERM stops the batch.
"""

import glob
import sys
import warnings
from pathlib import Path

from traffic3d.core.archive.catalog import find_runs
from traffic3d.core.errors import ConfigError, Traffic3dError, Traffic3dWarning
from traffic3d.core.fleet.camera_run import summary
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.interrupts import RunInterrupted
from traffic3d.core.runtime.runner import rerun, run


def _run_one(job: tuple[str, list[str], str, bool]) -> dict:
    config, overrides, out, force = job
    try:
        loaded = load_config(Path(config), [*overrides, f"output.dir={out}"])
        return summary(Path(out).name, Path(out), run(loaded, Path(out), force=force, quiet=True))
    except RunInterrupted:
        raise  # Ctrl-C or SIGTERM stops the batch, not just this run
    except Traffic3dError as exc:
        return failed(Path(out), exc)


def _rerun_one(job: tuple[str, str, str, list[str], bool]) -> dict:
    source, from_stage, out, overrides, force = job
    try:
        return summary(
            Path(out).name, Path(out), rerun(Path(source), from_stage, Path(out), overrides, force=force)
        )
    except RunInterrupted:
        raise
    except Traffic3dError as exc:
        return failed(Path(out), exc)


def failed(out: Path, error: Traffic3dError) -> dict:
    """The result of a batch's run that stopped on a user error: its one line, no frames."""
    return {"camera": out.name, "run_dir": str(out), "status": "failed", "frames": 0, "error": str(error)}


def report(results: list[dict]) -> int:
    """Print a batch's results, one line a run, and return the exit code: 0 when every run
    completed its work, 1 when any failed (each failure's line says why; a batch-wide error,
    such as a pattern that matches nothing, is an error of its own, code 2)."""
    for result in results:
        if result["status"] == "failed":
            print(f"{result['run_dir']}: failed: {result['error']}")
        else:
            print(f"{result['run_dir']}: {result['status']}, {result['frames']} frames")
    failures = sum(result["status"] == "failed" for result in results)
    if failures:
        print(f"traffic3d: {failures} of {len(results)} runs failed", file=sys.stderr)
    return 1 if failures else 0


def _map(function, jobs: list, engine: str, workers: int | None) -> list[dict]:
    if engine == "ray":
        from traffic3d.core.fleet.tasks import map_on_ray

        return map_on_ray(function, jobs, local_cpus=workers)
    return [function(job) for job in jobs]


def run_inputs(
    config: Path,
    patterns: list[str],
    out: Path,
    overrides: list[str],
    engine: str,
    workers: int | None,
    force: bool = False,
) -> list[dict]:
    """One run of `config` per file the patterns match, into `out/<file stem>/run`, locally or on Ray
    (with `force`, replacing the runs already there); a run that fails is reported and the others go
    on. Returns each run's summary."""
    inputs = sorted({Path(p).resolve() for pattern in patterns for p in glob.glob(pattern)})
    if not inputs:
        raise ConfigError(f"--inputs {' '.join(patterns)}: matches no file")
    stems = [p.stem for p in inputs]
    if len(set(stems)) != len(stems):
        raise ConfigError("--inputs: two inputs share a file name; their run directories would collide")
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        (str(config.resolve()), [*overrides, f"source.path={p}"], str((out / p.stem).resolve()), force)
        for p in inputs
    ]
    return _map(_run_one, jobs, engine, workers)


def rerun_archive(
    archive: Path,
    from_stage: str,
    out: Path,
    overrides: list[str],
    engine: str,
    workers: int | None,
    force: bool = False,
) -> list[dict]:
    """Rerun every completed run of an archive from `from_stage` with the overrides, into the same layout
    under `out` (with `force`, replacing the reruns already there); a run that fails is reported and the
    others go on. Returns each rerun's summary."""
    completed = [r for r in find_runs(archive) if r.completed]
    runs = [r for r in completed if r.manifest.committed_frame is not None]
    if len(runs) < len(completed):
        empty = [r.run_id for r in completed if r.manifest.committed_frame is None]
        warnings.warn(
            f"{archive}: {len(empty)} completed run(s) hold no frame and are not rerun ({', '.join(empty[:3])}"
            + (", ..." if len(empty) > 3 else "")
            + ")",
            Traffic3dWarning,
            stacklevel=2,
        )
    if not runs:
        raise ConfigError(f"{archive}: no completed run with frames to rerun")
    jobs = [
        (str(r.directory.resolve()), from_stage, str((out / r.run_id).resolve()), overrides, force)
        for r in runs
    ]
    return _map(_rerun_one, jobs, engine, workers)
