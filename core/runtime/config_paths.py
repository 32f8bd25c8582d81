"""A path type for config models: relative paths resolve against the config file's folder.

Validate with `context={"base_dir": folder}`; without a context, relative paths resolve against
the working directory. Resolved paths are absolute, so a manifest's config works from anywhere.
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
