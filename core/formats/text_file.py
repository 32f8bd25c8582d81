"""Reading a text input file (a config, a camera, annotations, JSON) with the one-line errors
users get for every kind of file: missing, a directory, unreadable, not UTF-8, malformed. A
name ending in `.gz` is read through gzip."""

import gzip
import json
import zlib
from pathlib import Path
from typing import Any

from traffic3d.core.errors import FormatError, Traffic3dError


def read_text(path: Path, what: str, error: type[Traffic3dError] = FormatError) -> str:
    """The UTF-8 text of the `what` file at `path` (`what` names it in messages: "config",
    "KPF", "camera"); raises `error` with the path when it cannot be had."""
    path = Path(path)
    if path.is_dir():
        raise error(f"{what} file {path} is a directory, not a file")
    if not path.is_file():
        raise error(f"{what} file {path} does not exist")
    try:
        data = path.read_bytes()
        if path.suffix == ".gz":
            data = gzip.decompress(data)
        return data.decode("utf-8")
    except (gzip.BadGzipFile, EOFError, zlib.error) as exc:
        raise error(f"{what} file {path}: damaged gzip data ({exc})") from None
    except UnicodeDecodeError as exc:
        raise error(f"{what} file {path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise error(f"{what} file {path} cannot be read ({exc.strerror or exc})") from None


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a JSON number")


def read_json(path: Path, what: str, error: type[Traffic3dError] = FormatError) -> Any:
    """The JSON of the `what` file at `path`, strictly: NaN and Infinity (which Python's json
    module accepts) are errors too, with the line."""
    text = read_text(path, what, error)
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{path}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    except ValueError as exc:
        raise error(f"{path}: {exc}") from None
