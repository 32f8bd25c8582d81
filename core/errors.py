"""The kinds of user error. The CLI prints each as one line on stderr and exits with code 2.

Each carries the file, key, line or frame it is about in its message. A bug is not one of these
and still ends in a traceback.
"""


def validation_line(error: Exception) -> str:
    """The first problem of a pydantic ValidationError as `where: what` on one line (any other
    error: its first line)."""
    problems = getattr(error, "errors", None)
    if callable(problems):
        first = problems()[0]
        where = ".".join(map(str, first["loc"])) or "the file"
        return f"{where}: {first['msg']}"
    return str(error).splitlines()[0] if str(error) else type(error).__name__


class Traffic3dError(Exception):
    """Base of every user-facing error."""


class ConfigError(Traffic3dError):
    """A run config, override or plugin setting is missing, malformed or unknown."""


class PluginError(Traffic3dError):
    """A plugin cannot be found, imported, or does not implement its stage."""


class SourceError(Traffic3dError):
    """A video, image folder, camera or stream cannot be opened or decoded."""


class FormatError(Traffic3dError):
    """A file (log, annotation, camera, index) is malformed or of an incompatible version."""


class CalibrationError(Traffic3dError):
    """Camera calibration input cannot give a camera (e.g. non-orthogonal vanishing points)."""


class Traffic3dWarning(UserWarning):
    """Something the user should know that does not stop the run (the CLI prints it as one
    line): a torn tail left out of a log, a camera that sees no road."""
