"""Sources: real clips from ../shared, image folders, and indices from timestamps."""

import cv2
import numpy as np
import pytest

from traffic3d.core.errors import SourceError
from traffic3d.core.sources import open_source
from traffic3d.core.sources.images import ImagesSourceConfig
from traffic3d.core.sources.video import VideoSourceConfig, frame_index_from_time


def test_a_real_clip_yields_every_frame_in_order(shared):
    path = shared / "data" / "videos" / "motorway_cctv_320x240.avi"
    with open_source(VideoSourceConfig(kind="video", path=path)) as source:
        assert (source.info.width_px, source.info.height_px) == (320, 240)
        metas = [meta for meta, image in source.frames()]
    assert [m.frame for m in metas] == list(range(748))
    assert metas[25].timestamp_s == pytest.approx(1.0)


def test_a_wrong_frame_rate_tag_can_be_overridden(shared):
    path = shared / "data" / "videos" / "motorway_cctv_320x240.avi"
    with open_source(VideoSourceConfig(kind="video", path=path, fps=12.5)) as source:
        assert source.info.fps == 12.5
        metas = [meta for meta, _ in source.frames()]
    assert [m.frame for m in metas] == list(range(748))  # still counted by the file's times
    assert metas[25].timestamp_s == pytest.approx(2.0)


INDEX_CASES = [
    pytest.param(1.0, 30.0, 29, 30, id="a timestamp gives its frame"),
    pytest.param(1.1, 30.0, 29, 33, id="a dropped frame does not shift later indices"),
    pytest.param(0.0, 30.0, 29, 30, id="a missing timestamp falls back to counting"),
    pytest.param(0.0, 30.0, None, 0, id="the first frame is frame 0"),
]


@pytest.mark.parametrize(("t", "fps", "previous", "expected"), INDEX_CASES)
def test_frame_index_comes_from_the_container_time(t, fps, previous, expected):
    assert frame_index_from_time(t, fps, previous) == expected


def test_an_image_folder_is_read_in_name_order(tmp_path):
    for i in (2, 0, 1):
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), np.full((10, 12, 3), i * 50, np.uint8))
    with open_source(ImagesSourceConfig(kind="images", path=tmp_path, fps=10)) as source:
        frames = list(source.frames())
    assert [m.frame for m, _ in frames] == [0, 1, 2]
    assert [int(img[0, 0, 0]) for _, img in frames] == [0, 50, 100]
    assert frames[2][0].timestamp_s == pytest.approx(0.2)


def test_an_undecodable_image_names_its_file_and_frame(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((4, 4, 3), np.uint8))
    (tmp_path / "b.png").write_bytes(b"garbage")
    with (
        open_source(ImagesSourceConfig(kind="images", path=tmp_path)) as source,
        pytest.raises(SourceError, match=r"b.png \(frame 1\)"),
    ):
        list(source.frames())
