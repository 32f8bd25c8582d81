"""Damaged input is reported, never hidden: a cut or corrupted video warns and records what it
lacks, a damaged JPEG is named, a camera that sees no road warns at once, and `render` to a
place it cannot write is an error, not a success with nothing written."""

import numpy as np
import pytest

from traffic3d.core.errors import SourceError, Traffic3dWarning
from traffic3d.core.formats.camera_yaml import write_camera_yaml
from traffic3d.core.geometry.synthetic_camera import look_at_camera
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.sources import open_source
from traffic3d.core.sources.images import ImagesSourceConfig
from traffic3d.core.sources.video import VideoSourceConfig
from traffic3d.plugins.ground import GroundConfig, GroundProjector

MOTORWAY = "data/videos/motorway_cctv_320x240.avi"  # 750 frames by its container


def _frames(path):
    with open_source(VideoSourceConfig(kind="video", path=path)) as source:
        return [meta.frame for meta, _ in source.frames()], source


def test_a_sound_clip_has_no_gap_and_no_warning(shared, recwarn):
    frames, source = _frames(shared / MOTORWAY)
    assert len(frames) >= 745 and source.gaps == []
    assert not [w for w in recwarn if issubclass(w.category, Traffic3dWarning)]


def test_a_video_cut_in_half_warns_with_both_counts_and_records_the_gap(shared, tmp_path):
    data = (shared / MOTORWAY).read_bytes()
    half = tmp_path / "half.avi"
    half.write_bytes(data[: len(data) // 2])
    with pytest.warns(Traffic3dWarning, match=r"lists 750 frames, \d+ could be decoded"):
        frames, source = _frames(half)
    assert 300 < len(frames) < 450
    assert source.gaps[-1]["end"] and source.gaps[-1]["frames_missing"] > 300


def test_garbage_inside_a_video_warns_and_its_frames_never_repeat(shared, tmp_path):
    data = bytearray((shared / MOTORWAY).read_bytes())
    middle = len(data) // 2
    data[middle : middle + 20_000] = (
        np.random.default_rng(1).integers(0, 256, 20_000, dtype=np.uint8).tobytes()
    )
    damaged = tmp_path / "damaged.avi"
    damaged.write_bytes(bytes(data))
    with pytest.warns(Traffic3dWarning, match="cut or damaged"):
        frames, source = _frames(damaged)
    assert frames == sorted(set(frames)) and source.gap_count >= 1


def test_a_damaged_jpeg_is_named_with_its_frame(tmp_path):
    import cv2

    image = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    for i in range(2):
        cv2.imwrite(str(tmp_path / f"{i:03d}.jpg"), image)
    data = (tmp_path / "001.jpg").read_bytes()
    (tmp_path / "001.jpg").write_bytes(data[: len(data) // 2])
    with (
        open_source(ImagesSourceConfig(kind="images", path=tmp_path)) as source,
        pytest.warns(Traffic3dWarning, match=r"001\.jpg \(frame 1\) is damaged"),
    ):
        assert len(list(source.frames())) == 2


@pytest.mark.parametrize(
    ("pitch_down_rad", "height_m", "road_height_m", "said"),
    [
        (-0.3, 9.0, 0.0, "looking up"),
        (0.35, -2.0, 0.0, "below the road"),
        (0.35, 9.0, 12.0, "road_height_m 12"),
    ],
    ids=["a camera looking up", "a camera below the road", "a road put above the camera"],
)
def test_a_camera_that_sees_no_road_warns_at_stream_start(
    tmp_path, pitch_down_rad, height_m, road_height_m, said
):
    camera = look_at_camera(np.array([0.0, 0.0, height_m]), 0.0, pitch_down_rad, 800, 640, 360)
    write_camera_yaml(tmp_path / "camera.yaml", camera, "synthetic")
    projector = GroundProjector(GroundConfig(camera=tmp_path / "camera.yaml", road_height_m=road_height_m))
    with pytest.warns(Traffic3dWarning, match=f"no pixel of the image meets the road.*{said}"):
        projector.traffic3d_stream_start(stream=StreamInfo("test", 30, 640, 360))


def test_a_camera_that_sees_the_road_starts_quietly(tmp_path, recwarn):
    camera = look_at_camera(np.array([0.0, 0.0, 9.0]), 0.0, 0.35, 800, 640, 360)
    write_camera_yaml(tmp_path / "camera.yaml", camera, "synthetic")
    GroundProjector(GroundConfig(camera=tmp_path / "camera.yaml")).traffic3d_stream_start(
        stream=StreamInfo("test", 30, 640, 360)
    )
    assert not [w for w in recwarn if issubclass(w.category, Traffic3dWarning)]


def test_render_to_a_place_it_cannot_write_is_an_error(shared, tmp_path):
    from traffic3d.core.runtime.config import load_config
    from traffic3d.core.runtime.runner import run
    from traffic3d.core.tools.render import render_run

    from .conftest import REPO

    config = load_config(REPO / "configs" / "motorway-cctv.yaml", [f"source.path={shared / MOTORWAY}"])
    run(config, tmp_path / "run", quiet=True)
    with pytest.raises(SourceError, match="cannot be written as an MP4 video"):
        render_run(tmp_path / "run", tmp_path / "no-such-folder" / "out.mp4", "0:20")
    assert render_run(tmp_path / "run", tmp_path / "out.mp4", "0:20") == 20
