"""The one progress display: frames of a run and bytes of a download, on a terminal only."""

import io

import pytest

from traffic3d.core.runtime.progress import Progress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(
    ("settings", "ticks", "expected"),
    [
        ({"total": 10}, [1] * 10, "[##############################] 10/10 frames"),
        ({"total": None}, [1] * 3, "3 frames"),
        ({"total": 4_000_000, "unit": "MB", "scale": 1e6, "label": "yolox"}, [2_000_000] * 2, "yolox: [#"),
    ],
)
def test_progress_draws_on_a_terminal(monkeypatch, settings, ticks, expected):
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    progress = Progress(every_s=0.0, **settings)
    for amount in ticks:
        progress.tick(amount)
    progress.close()
    last = terminal.getvalue().rstrip("\n").split("\r")[-1]
    assert last.startswith(expected)
    if settings.get("unit") == "MB":
        assert "4.0/4.0 MB" in last and "MB/s" in last


def test_progress_is_silent_off_a_terminal_and_when_quiet(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr("sys.stderr", log)
    for quiet in (False, True):
        progress = Progress(5, quiet=quiet, every_s=0.0)
        progress.tick(5)
        progress.close()
    assert log.getvalue() == ""
