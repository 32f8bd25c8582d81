"""`traffic3d serve RUN_DIR|CONFIG|ARCHIVE|FLEET [--host H] [--port P] [--token T] [--alerts FILE]`,
and the labelling page of `traffic3d calibrate LINES.yaml --label` (`labeller_app.py`).

An archive (a folder of runs) or a fleet file (its archive) is served as one page of tiles, a
camera each (`archive_app.py`).

A run directory is served as it is: a finished run as a player, a run still being written
(another process) as it grows. A config is run by `traffic3d run` in a process of its own while
its run directory is served live; stopping the server interrupts the run as Ctrl-C does. The server binds to 127.0.0.1 unless told otherwise; bound anywhere else it needs
a token, and makes one (printed) if none is given.
"""

import secrets
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import uvicorn
import yaml

from traffic3d.core.calibration.labelling import LabelSession
from traffic3d.core.errors import ConfigError
from traffic3d.core.fleet.fleet_file import read_fleet
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.manifest import MANIFEST
from traffic3d.core.serve.alerts import AlertWatcher, read_alerts
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.archive_app import make_archive_app
from traffic3d.core.serve.labeller_app import make_labeller_app
from traffic3d.core.serve.run_view import RunView

LOOPBACK = {"127.0.0.1", "localhost", "::1"}


def start_run_process(config: Path, force: bool = False) -> tuple[Path, subprocess.Popen]:
    """`traffic3d run CONFIG` in a process of its own, once its manifest is written: the chain
    does not share the server's interpreter (and its lock), so serving costs it no more than
    the server's own CPU."""
    loaded = load_config(config)  # a bad config fails here, in one line
    run_dir = loaded.config.output.dir
    if run_dir is None:
        raise ConfigError(f"{config}: no output.dir in the config; serve runs it there")
    command = [sys.executable, "-m", "traffic3d.core.cli", "run", str(config), "-q"]
    child = subprocess.Popen(command + (["--force"] if force else []))
    deadline = time.monotonic() + 30
    while not (Path(run_dir) / MANIFEST).is_file():
        if time.monotonic() > deadline or child.poll() is not None:
            stop_run_process(child)
            raise ConfigError(f"{config}: the run did not start (see its manifest in {run_dir})")
        time.sleep(0.05)
    return Path(run_dir), child


def stop_run_process(child: subprocess.Popen, timeout_s: float = 15.0) -> None:
    """Interrupt the run as Ctrl-C does (it finishes its frame and closes its logs)."""
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(timeout_s)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def _archive_of(target: Path) -> Path | None:
    """The archive a target names: a folder of runs, or a fleet file's archive."""
    if target.is_dir() and not (target / MANIFEST).is_file() and any(target.rglob(MANIFEST)):
        return target
    if target.is_file() and target.suffix in (".yaml", ".yml"):
        try:
            raw = yaml.safe_load(target.read_text(encoding="utf-8"))
        except (yaml.YAMLError, OSError, UnicodeDecodeError):
            return None  # not a fleet file: load_config says what is wrong with it
        if isinstance(raw, dict) and "cameras" in raw and "archive" in raw:
            fleet, _ = read_fleet(target)
            return Path(fleet.archive)
    return None


def _address(host: str, port: int, token: str | None) -> tuple[str | None, str]:
    """The token the page needs (made when it is bound beyond this machine and none was given)
    and the address to open it at."""
    if host not in LOOPBACK and token is None:
        token = secrets.token_urlsafe(18)
    return token, f"http://{host}:{port}/" + (f"?token={token}" if token else "")


def serve(
    target: Path,
    host: str = "127.0.0.1",
    port: int = 8000,
    token: str | None = None,
    alerts: Path | None = None,
    force: bool = False,
) -> None:
    """Serve the operator's page over a run directory, an archive, or a config (run as a child process while
    the page follows it), until interrupted."""
    token, shown = _address(host, port, token)
    archive = _archive_of(target)
    if force and (archive is not None or (target / MANIFEST).is_file()):
        raise ConfigError(
            f"serve {target}: --force applies to a run config (it replaces the run in its directory)"
        )
    if archive is not None:
        archive.mkdir(parents=True, exist_ok=True)  # a fleet's, served before it starts: its cameras join
        rules = read_alerts(alerts) if alerts is not None else None
        app = make_archive_app(archive, token, rules)
        said = f", alerts by {len(rules.rules)} rule(s) on every running camera" if rules else ""
        print(f"traffic3d serve: the cameras of {archive} at {shown}{said}", flush=True)
        try:
            uvicorn.run(app, host=host, port=port, log_level="warning")
        finally:
            for watcher in app.state.alert_watchers:
                watcher.stop()
        return
    child = None
    if (target / MANIFEST).is_file():
        run_dir = target
    elif target.is_file():
        run_dir, child = start_run_process(target, force)
    else:
        raise ConfigError(
            f"serve {target}: neither a run directory, an archive, a fleet file nor a run config"
        )
    view = RunView(run_dir)
    watcher = None
    if alerts is not None:
        started = datetime.fromisoformat(view.manifest.started_at)
        watcher = AlertWatcher(
            run_dir, read_alerts(alerts), started, positions=view.positions, picture=view.frame_jpeg
        ).start()
    print(f"traffic3d serve: {run_dir} at {shown}", flush=True)
    try:
        uvicorn.run(make_app(view, token, watcher), host=host, port=port, log_level="warning")
    finally:
        if watcher is not None:
            watcher.stop()
        if child is not None:
            stop_run_process(child)


def serve_labeller(
    session: LabelSession, host: str = "127.0.0.1", port: int = 8000, token: str | None = None
) -> None:
    """The labelling page of `traffic3d calibrate LINES.yaml --label` until Ctrl-C."""
    token, shown = _address(host, port, token)
    print(
        f"traffic3d calibrate --label: label {session.lines_path} on {session.frame_source} at {shown} "
        f"(save writes it and {session.camera_path}; Ctrl-C ends)",
        flush=True,
    )
    uvicorn.run(make_labeller_app(session, token), host=host, port=port, log_level="warning")
