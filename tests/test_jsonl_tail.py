"""Following events.jsonl as a run writes it: whole lines only, a file written anew followed
from its start again, a damaged line left out with a warning and the lines after it kept; and
the page's event list read the same way, a look reading only what was appended."""

import json

import pytest

from traffic3d.core.errors import Traffic3dWarning
from traffic3d.core.serve import jsonl_tail
from traffic3d.core.serve.jsonl_tail import JsonlTail


def _line(k: int) -> bytes:
    return (json.dumps({"event_type": "stop", "start_frame": k}) + "\n").encode()


def test_whole_lines_come_once_and_half_a_line_waits(tmp_path):
    path = tmp_path / "events.jsonl"
    tail = JsonlTail(path)
    assert tail.new_records() == []  # no file yet
    path.write_bytes(_line(0) + _line(1)[:7])
    assert [r["start_frame"] for r in tail.new_records()] == [0]
    with path.open("ab") as handle:
        handle.write(_line(1)[7:] + _line(2))
    assert [r["start_frame"] for r in tail.new_records()] == [1, 2]
    assert tail.new_records() == [] and tail.restarts == 0


def test_a_file_written_anew_is_followed_from_its_start(tmp_path):
    path = tmp_path / "events.jsonl"
    path.write_bytes(_line(0) + _line(1) + _line(2))
    tail = JsonlTail(path)
    assert len(tail.new_records()) == 3
    path.write_bytes(_line(0))  # a resume writes the events it kept again
    assert [r["start_frame"] for r in tail.new_records()] == [0] and tail.restarts == 1
    replaced = tmp_path / "new.jsonl"
    replaced.write_bytes(_line(0) + _line(5) + _line(6))
    replaced.replace(path)  # another file in its place, longer than the last
    assert [r["start_frame"] for r in tail.new_records()] == [0, 5, 6] and tail.restarts == 2


def test_a_damaged_line_is_left_out_with_a_warning_naming_it_and_the_rest_come(tmp_path):
    path = tmp_path / "events.jsonl"
    path.write_bytes(_line(0) + b'{"event_type": "st\xff\n' + _line(2))
    with pytest.warns(Traffic3dWarning, match=r"events.jsonl:2: not a JSON line; left out"):
        records = JsonlTail(path).new_records()
    assert [r["start_frame"] for r in records] == [0, 2]


def test_the_pages_event_list_reads_only_what_was_appended(tmp_path, monkeypatch):
    from traffic3d.core.runtime.config import load_config
    from traffic3d.core.runtime.runner import run
    from traffic3d.core.serve.run_view import RunView

    from .conftest import chain_config, write_yaml

    run_dir = tmp_path / "run"
    run(load_config(write_yaml(tmp_path / "run.yaml", chain_config(run_dir, frames=40))), run_dir, quiet=True)
    path = run_dir / "events.jsonl"
    written = path.read_bytes().splitlines(keepends=True)
    assert written, "the run wrote events"
    view = RunView(run_dir)
    assert view.events() == [json.loads(line) for line in written]
    read: list[int] = []  # bytes each look read

    class Counted:
        def __init__(self, *args):
            self.handle = open(*args)  # noqa: SIM115 (closed by __exit__)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def seek(self, offset):
            self.handle.seek(offset)

        def read(self):
            data = self.handle.read()
            read.append(len(data))
            return data

    monkeypatch.setattr(jsonl_tail, "open", Counted, raising=False)
    with path.open("ab") as handle:
        handle.write(_line(99))
    assert view.events()[-1]["start_frame"] == 99 and view.events()[-1] == json.loads(_line(99))
    assert read == [len(_line(99)), 0]  # the line appended, then nothing
    path.write_bytes(_line(7))  # written anew
    assert [e["start_frame"] for e in view.events()] == [7] and read[-1] == len(_line(7))
