"""Bad values in the annotation and scoring files a user brings are refused with one line that
names the file and the place: frame numbers out of range or not whole, NaN where a number must
be, a frame rate of zero, names that are not names, actors without ids."""

import json

import pytest

from traffic3d.core.actev.files import read_file_index, read_instances
from traffic3d.core.errors import FormatError
from traffic3d.core.formats.kpf import read_activities, read_geom
from traffic3d.core.formats.mot_detections import read_mot

GEOM = "- {{ geom: {{id1: 5, id0: 1, ts0: {ts0}, g0: {g0}, keyframe: true }} }}\n"
ACT = (
    "- {{act: {{act2: {{vehicle_turns_left: 1.0}}, id2: 3, timespan: [{{tsr0: [{start}, {end}]}}], "
    "actors: [{actor}]}}}}\n"
)


@pytest.mark.parametrize(
    ("ts0", "g0", "message"),
    [
        ("3000000000", "1 2 30 40", r"ts0: frame 3000000000 is outside 0\.\.10000000"),
        ("-5", "1 2 30 40", r"ts0: frame -5 is outside"),
        ("12", "1 2 . 40", "g0 is not four finite numbers"),
    ],
    ids=["a frame beyond any video", "a negative frame", "a box that is not numbers"],
)
def test_kpf_boxes(tmp_path, ts0, g0, message):
    path = tmp_path / "geom.yml"
    path.write_text(GEOM.format(ts0=10, g0="1 2 30 40") + GEOM.format(ts0=ts0, g0=g0))
    with pytest.raises(FormatError, match=rf"geom\.yml line 2.*{message}"):
        read_geom(path)


@pytest.mark.parametrize(
    ("start", "end", "actor", "message"),
    [
        (10, 3000000000, "{id1: 4, timespan: [{tsr0: [10, 20]}]}", "frame 3000000000 is outside"),
        (30, 20, "{id1: 4, timespan: [{tsr0: [10, 20]}]}", "ends before it starts"),
        (10, 20, "{timespan: [{tsr0: [10, 20]}]}", "actor without an integer id1"),
        (10, 20, "{id1: .nan, timespan: [{tsr0: [10, 20]}]}", "actor without an integer id1"),
    ],
    ids=["a huge frame", "a span that ends before it starts", "an actor without id1", "an id1 of NaN"],
)
def test_kpf_activities(tmp_path, start, end, actor, message):
    path = tmp_path / "activities.yml"
    path.write_text(ACT.format(start=start, end=end, actor=actor))
    with pytest.raises(FormatError, match=rf"activities\.yml line 1.*{message}"):
        read_activities(path)


def _activity(**changes):
    item = {
        "activity": "vehicle_turns_left",
        "activityID": 1,
        "presenceConf": 0.5,
        "localization": {"a.mp4": {"10": 1, "20": 0}},
    }
    item.update(changes)
    return item


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (json.dumps({"activities": [_activity()]}).replace("0.5", "NaN"), "NaN is not a JSON number"),
        (json.dumps({"activities": [_activity(activity=7)]}), r"activities\[0\]: activity must be a name"),
        (
            json.dumps({"activities": [_activity(localization={"a.mp4": {"-4": 1, "20": 0}})]}),
            "frame -4 is outside",
        ),
        (
            json.dumps({"activities": [_activity(localization={"a.mp4": {"10": 1, "9e9": 0}})]}),
            "is not a whole number",
        ),
    ],
    ids=[
        "presenceConf NaN",
        "an activity that is not a name",
        "a negative frame",
        "a frame that is no integer",
    ],
)
def test_actev_system_output(tmp_path, text, message):
    path = tmp_path / "sys.json"
    path.write_text(text)
    with pytest.raises(FormatError, match=message):
        read_instances(path, system=True)


@pytest.mark.parametrize("framerate", [0, -30, "30"], ids=["zero", "negative", "a string"])
def test_actev_file_index_frame_rate(tmp_path, framerate):
    path = tmp_path / "file-index.json"
    path.write_text(json.dumps({"a.mp4": {"framerate": framerate, "selected": {"0": 1, "100": 0}}}))
    with pytest.raises(FormatError, match=r"a\.mp4\.framerate"):
        read_file_index(path)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("1,-1,10,20,nan,40,0.9", "must be finite"),
        ("1,-1,10,20,30,40,inf", "must be finite"),
        ("0,-1,10,20,30,40,0.9", "frame 0 is outside 1"),
        ("3000000000,-1,10,20,30,40,0.9", "frame 3000000000 is outside"),
    ],
    ids=["a NaN width", "an infinite score", "frame 0 (MOT counts from 1)", "a huge frame"],
)
def test_mot_detections(tmp_path, line, message):
    path = tmp_path / "det.txt"
    path.write_text("1,-1,10,20,30,40,0.9\n" + line + "\n")
    with pytest.raises(FormatError, match=rf"det\.txt line 2.*{message}"):
        read_mot(path, "car")
