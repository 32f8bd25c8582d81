"""The ActEV scorer against the official scorer's outputs on every shared test vector."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from traffic3d.core.actev.files import (
    FileEntry,
    Instance,
    read_activity_index,
    read_file_index,
    read_instances,
    system_output,
    write_json,
)
from traffic3d.core.actev.report import write_report
from traffic3d.core.actev.scoring import score
from traffic3d.core.actev.signals import format_signal, parse_signal
from traffic3d.core.errors import FormatError

from .conftest import shared_dir

VECTORS = sorted(p.name for p in (shared_dir() / "scorer-vectors").glob("v*"))
PROTOCOLS = ["ActEV19_AD_V2", "ActEV_SDL_V2"]


def _score_vector(name, protocol):
    folder = shared_dir() / "scorer-vectors" / name
    refs, _ = read_instances(folder / "ref.json", system=False)
    systems, files = read_instances(folder / "sys.json", system=True)
    return score(
        refs,
        systems,
        read_file_index(folder / "file-index.json"),
        read_activity_index(folder / "activity-index.json"),
        protocol,
        files,
    ), folder / f"out_{protocol}"


def _official(path):
    rows = {}
    for line in path.read_text().splitlines()[1:]:
        *key, value = line.split("|")
        rows[tuple(key)] = None if value == "None" else float(value)
    return rows


def _same(got, expected):
    if expected is None or got is None:
        return got is expected
    return abs(got - expected) <= 1e-9


@pytest.mark.parametrize("protocol", PROTOCOLS)
@pytest.mark.parametrize("vector", VECTORS)
def test_every_number_matches_the_official_scorer(vector, protocol):
    result, out = _score_vector(vector, protocol)
    by_activity = _official(out / "scores_by_activity.csv")
    ours = {(a, m): v for a, r in result.activities.items() for m, v in r.metrics.items()}
    assert set(ours) == set(by_activity)
    wrong = {k: (ours[k], v) for k, v in by_activity.items() if not _same(ours[k], v)}
    assert not wrong
    aggregated = {k[0]: v for k, v in _official(out / "scores_aggregated.csv").items()}
    assert set(result.aggregated) == set(aggregated)
    assert all(_same(result.aggregated[k], v) for k, v in aggregated.items())


@pytest.mark.parametrize("vector", VECTORS)
def test_the_written_csvs_are_laid_out_like_the_official_ones(vector, tmp_path):
    result, out = _score_vector(vector, "ActEV19_AD_V2")
    write_report(result, tmp_path)
    for name in (
        "scores_by_activity.csv",
        "scores_aggregated.csv",
        "alignment.csv",
        "scores_by_activity_and_threshold.csv",
    ):
        ours = [line.split("|")[:-1] for line in (tmp_path / name).read_text().splitlines()]
        theirs = [line.split("|")[:-1] for line in (out / name).read_text().splitlines()]
        assert ours == theirs, name
    assert (tmp_path / "DET_RFA.png").stat().st_size > 0 and (tmp_path / "scores.json").exists()


def test_the_worked_example_of_v1():
    result, _ = _score_vector("v1_basic", "ActEV19_AD_V2")
    left = result.activities["vehicle_turning_left"]
    assert [(p.threshold, p.p_miss, p.rfa, p.tfa_numer) for p in left.points] == [
        (0.7, 1.0, 0.2, 200),
        (0.6, 0.5, 0.2, 200),
        (0.4, 0.5, 0.4, 350),
    ]
    assert left.metrics["AUDC@1rfa"] == pytest.approx(0.6)


segments = st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 500)), max_size=6).map(
    lambda pairs: sorted({(s, s + d) for s, d in pairs})
)


@given(segments)
def test_signal_round_trip(spans):
    merged = []
    for start, end in spans:
        if merged and start <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], end))
        else:
            merged.append((start, end))
    if merged:
        assert parse_signal(format_signal(merged), "x") == merged


@pytest.mark.parametrize(
    ("signal", "message"),
    [
        pytest.param({"10": 1}, "never off", id="a span that never ends"),
        pytest.param({"a": 1, "20": 0}, "frame 'a' is not a whole number", id="a key that is not a frame"),
        pytest.param({"-5": 1, "20": 0}, "frame -5 is outside", id="a negative frame"),
        pytest.param({"10": 1, "3000000000": 0}, "frame 3000000000 is outside", id="a huge frame"),
        pytest.param({"10": 1, "20": "0"}, "is not 0 or 1", id="a value that is a string"),
        pytest.param({"10": 2, "20": 0}, "not 0 or 1", id="a value that is not 0 or 1"),
        pytest.param({}, "non-empty", id="an empty signal"),
    ],
)
def test_a_malformed_signal_is_refused(signal, message):
    with pytest.raises(FormatError, match=message):
        parse_signal(signal, "sys.json activities[0]")


def test_system_output_round_trip(tmp_path):
    instances = [Instance("vehicle_turns_left", 3, "a.mp4", [(10, 50)], 0.75)]
    write_json(tmp_path / "sys.json", system_output(instances, ["a.mp4"]))
    again, files = read_instances(tmp_path / "sys.json", system=True)
    assert again == instances and files == ["a.mp4"]


def test_an_instance_in_a_file_missing_from_the_index_is_named():
    index = {"a.mp4": FileEntry(30.0, [(1, 9001)])}
    refs = [Instance("x", 1, "b.mp4", [(10, 50)])]
    with pytest.raises(FormatError, match=r"'b\.mp4', which is not in the file index"):
        score(refs, [], index, ["x"])
