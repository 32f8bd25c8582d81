"""Path types for config models: relative paths resolve against the config file's folder.

Validate with `context={"base_dir": folder}`; without a context, relative paths resolve against
the working directory. Resolved paths are absolute, so a manifest's config works from anywhere.
`ConfigFile` is a `ConfigPath` that must name an existing file (the settings error then names
the key and the path).
"""

from pathlib import Path
from typing import Annotated

from pydantic import AfterValidator, ValidationInfo


def _resolve(path: Path, info: ValidationInfo) -> Path:
    path = path.expanduser()
    if not path.is_absolute():
        base = (info.context or {}).get("base_dir") or Path.cwd()
        path = Path(base) / path
    return path.resolve()


ConfigPath = Annotated[Path, AfterValidator(_resolve)]


def _is_file(path: Path) -> Path:
    if not path.is_file():
        raise ValueError(f"file {path} does not exist")
    return path


ConfigFile = Annotated[Path, AfterValidator(_resolve), AfterValidator(_is_file)]
