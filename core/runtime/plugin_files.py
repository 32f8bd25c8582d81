"""A run's file plugins, checked before their code runs again.

A config that names a plugin file runs that file's code. Its SHA-256 is kept in the manifest
and in its stage's hash, so `run --resume` and `rerun` refuse to mix a run's records with the
output of edited code, and say so before the edited file is imported.
"""

from pathlib import Path

from traffic3d.core.errors import ConfigError
from traffic3d.core.runtime.loader import file_sha256, split_attribute
from traffic3d.core.runtime.manifest import Manifest


def check_plugin_files(manifest: Manifest, run_dir: Path) -> None:
    """Raise ConfigError when a file plugin the run used is gone or its code changed."""
    for stage, entries in manifest.plugins.items():
        for entry in entries:
            if entry.code_sha256 is None:
                continue
            path = Path(split_attribute(entry.origin)[0])
            if not path.is_file():
                raise ConfigError(f"{run_dir}: {stage} plugin file {path} no longer exists")
            if file_sha256(path) != entry.code_sha256:
                raise ConfigError(
                    f"{run_dir}: {stage} plugin file {path} changed since the run started; "
                    "run the config again (its records came from the old code)"
                )
