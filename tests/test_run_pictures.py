"""A run's frames read again by number (`RunPictures`) for the page and `render`: a video's
frames, an image folder's files, and a live source's stills (one every `every_s`, the last
`held_s` of them kept and each event's for good), the page drawing a frame from the still nearest
it with that still's own boxes."""

import cv2
import numpy as np
from fastapi.testclient import TestClient

from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.inspect import inspect_run
from traffic3d.core.runtime.runner import rerun, run
from traffic3d.core.runtime.stills import Stills, kept_frames, still_path
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.run_view import RunView
from traffic3d.schemas import Event, FrameMeta

from .conftest import chain_config, write_yaml


def _meta(frame: int, fps: float = 10.0) -> FrameMeta:
    return FrameMeta(frame=frame, source="camera:0", timestamp_s=frame / fps, width_px=1280, height_px=720)


def _image(frame: int) -> np.ndarray:
    image = np.zeros((720, 1280, 3), np.uint8)
    cv2.putText(image, str(frame), (100, 400), cv2.FONT_HERSHEY_SIMPLEX, 8, (255, 255, 255), 20)
    return image


def test_a_still_every_half_second_the_last_two_seconds_kept_and_an_event_s_for_good(tmp_path):
    stills = Stills(tmp_path, every_s=0.5, held_s=2.0, width_px=640)
    for frame in range(0, 60):
        stills.see(_meta(frame), _image(frame))
        if frame == 30:  # an event from frame 20 to 26, decided at frame 30: its middle is 23
            stills.keep_for(
                [
                    Event(
                        frame=30,
                        event_type="vehicle_stops",
                        start_frame=20,
                        end_frame=26,
                        track_ids=[1],
                        score=1,
                    )
                ]
            )
    assert kept_frames(tmp_path) == [25, 35, 40, 45, 50, 55]  # 25: nearest 23 of those kept then
    still = cv2.imread(str(still_path(tmp_path, 55)))
    assert still.shape == (360, 640, 3)  # shrunk to 640 wide, as the source's aspect
    assert not list((tmp_path / "stills").glob("*.tmp"))


def _run(tmp_path, keep: str):
    tmp_path.mkdir(parents=True, exist_ok=True)
    config = chain_config(tmp_path / "run", frames=120)
    config["output"]["stills"] = {"keep": keep, "every_s": 0.2, "held_s": 1.0}
    run(load_config(write_yaml(tmp_path / "run.yaml", config)), tmp_path / "run", quiet=True)
    return tmp_path / "run"


def test_a_run_s_page_draws_a_frame_from_its_nearest_still_with_that_still_s_boxes(tmp_path):
    run_dir = _run(tmp_path, "always")
    kept = kept_frames(run_dir)
    assert kept and len(kept) < 120 / 6  # a few seconds' worth and the events', not every frame
    view = RunView(run_dir)
    client = TestClient(make_app(view))
    assert client.get("/api/run").json()["pictures"] == "stills"
    assert inspect_run(run_dir)["stills"] == len(kept)  # and inspect counts them
    decided_soon = [e for e in client.get("/api/events").json() if e["frame"] - e["start_frame"] < 30]
    assert decided_soon
    for event in decided_soon:  # decided within held_s of their middle: each thumbnail has its still
        middle = (event["start_frame"] + event["end_frame"]) // 2
        nearest = view.pictures._still_near(middle)
        assert nearest is not None and abs(nearest - middle) <= 7  # a still every 0.2 s at 30 fps
    frame = kept[-1] + 1
    drawn = cv2.imdecode(
        np.frombuffer(client.get(f"/api/frame/{frame}.jpg").content, np.uint8), cv2.IMREAD_COLOR
    )
    assert drawn.shape[:2] == (120, 160) and float(drawn.std()) > 5  # the still, not grey
    assert client.get(f"/api/frame/{frame}.jpg").content == client.get(f"/api/frame/{kept[-1]}.jpg").content


def test_a_file_source_keeps_no_stills_by_default_and_a_rerun_carries_a_live_run_s(tmp_path):
    assert kept_frames(_run(tmp_path / "file", "live")) == []  # its page reads the source again
    run_dir = _run(tmp_path / "kept", "always")
    again = rerun(run_dir, "events", tmp_path / "again", [])
    assert again.status == "completed" and kept_frames(tmp_path / "again") == kept_frames(run_dir)


def test_an_image_folder_s_run_is_drawn_from_its_files_on_the_page_and_by_render(tmp_path):
    """`render` of an image folder's run drew nothing ("no frame could be read") and its page was
    grey: only a video was read again."""
    from traffic3d.core.sources.pictures import RunPictures
    from traffic3d.core.tools.render import render_run

    folder = tmp_path / "frames"
    folder.mkdir()
    for frame in range(30):
        cv2.imwrite(str(folder / f"{frame:03d}.png"), cv2.resize(_image(frame), (160, 120)))
    config = chain_config(tmp_path / "run", frames=30)
    config["source"] = {"kind": "images", "path": str(folder), "fps": 10}
    run(load_config(write_yaml(tmp_path / "run.yaml", config)), tmp_path / "run", quiet=True)
    pictures = RunPictures(tmp_path / "run", {"kind": "images", "path": str(folder)}, (160, 120))
    image, frame = pictures.picture(17)
    assert frame == 17 and np.array_equal(image, cv2.imread(str(folder / "017.png")))
    assert pictures.picture(30) is None  # past the folder's last file
    assert TestClient(make_app(RunView(tmp_path / "run"))).get("/api/run").json()["pictures"] == "images"
    assert render_run(tmp_path / "run", tmp_path / "out.mp4") == 30
