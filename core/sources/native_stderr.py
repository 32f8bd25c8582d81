"""What a native decoder (libjpeg, FFmpeg) writes straight to file descriptor 2, captured.

Such libraries print their complaints ("Premature end of JPEG file") before and around our
one-line errors, with no file or frame named. `captured_stderr` takes them while a decode
runs, so the caller can say what they mean, with the file and the frame.
"""

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Redirect fd 2 for the block; the list holds what was written there, once it ends."""
    out: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace").strip()
            if text:
                out.extend(text.splitlines())
