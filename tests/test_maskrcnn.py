"""The `maskrcnn` detector's whole code path on the real architecture with random weights
(no network here for the COCO weights): outlines from masks, 1024-value region features."""

import numpy as np
import pytest

from traffic3d.core.errors import ConfigError, FormatError
from traffic3d.core.hooks import StreamInfo
from traffic3d.plugins.deepsort import DeepSort, DeepSortConfig
from traffic3d.plugins.maskrcnn import COCO_VEHICLE_LABELS, MaskRcnn, MaskRcnnConfig, mask_outline
from traffic3d.schemas import FrameMeta

EXTRA = "the maskrcnn extra (torch, torchvision) is not installed: pip install -e '.[maskrcnn]'; .ci/run installs it"
torch = pytest.importorskip("torch", reason=EXTRA)
maskrcnn_resnet50_fpn = pytest.importorskip(
    "torchvision.models.detection", reason=EXTRA
).maskrcnn_resnet50_fpn


@pytest.fixture(scope="module")
def random_weights(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("maskrcnn") / "random.pt"
    torch.save(maskrcnn_resnet50_fpn(weights=None, weights_backbone=None).state_dict(), path)
    return path


def _frame(i=0):
    rng = np.random.default_rng(i)
    image = np.full((180, 320, 3), 90, np.uint8)
    image[60:120, 100:200] = rng.integers(0, 255, (60, 100, 3))
    return FrameMeta(frame=i, source="t", timestamp_s=i / 30, width_px=320, height_px=180), image


def test_every_detection_has_an_outline_and_region_features(random_weights):
    everything = {i: "car" for i in range(1, 91)}  # random weights: keep every class to see the path run
    detector = MaskRcnn(
        MaskRcnnConfig(weights=random_weights, score_min=0.0, min_size_px=180, labels=everything)
    )
    meta, image = _frame()
    found = detector.traffic3d_detect(meta, image)
    assert found
    assert all(len(d.appearance) == 1024 for d in found)
    assert any(d.contour_px for d in found)
    assert all(0 <= d.box_px[0] < d.box_px[2] <= 320 for d in found)


def test_only_cars_buses_and_trucks_are_kept_by_default(random_weights):
    detector = MaskRcnn(MaskRcnnConfig(weights=random_weights, score_min=0.0, min_size_px=180))
    found = detector.traffic3d_detect(*_frame())
    assert {d.class_name for d in found} <= set(COCO_VEHICLE_LABELS.values())


def test_deepsort_tracks_on_its_appearance_vectors(random_weights):
    detector = MaskRcnn(
        MaskRcnnConfig(
            weights=random_weights, score_min=0.0, min_size_px=180, labels={i: "car" for i in range(1, 91)}
        )
    )
    tracker = DeepSort(DeepSortConfig(n_init=1))
    tracker.traffic3d_stream_start(StreamInfo("t", 30, 320, 180))
    meta, image = _frame()
    detections = detector.traffic3d_detect(meta, image)[:5]
    tracks = tracker.traffic3d_track(meta, detections)
    assert len(tracks) == len(detections) and all(len(t.gallery) == 1 for t in tracker.tracks)


def test_a_file_that_is_not_a_state_dict_is_refused(tmp_path):
    bad = tmp_path / "bad.pt"
    torch.save({"nothing": torch.zeros(1)}, bad)
    with pytest.raises(FormatError, match="is not a Mask R-CNN ResNet-50 FPN state dict"):
        MaskRcnn(MaskRcnnConfig(weights=bad))
    with pytest.raises(ConfigError, match="does not exist"):
        MaskRcnn(MaskRcnnConfig(weights=tmp_path / "none.pt"))


def test_mask_outline_is_the_hull_of_the_largest_region():
    mask = np.zeros((50, 50), bool)
    mask[10:20, 10:30] = True
    outline = np.array(mask_outline(mask))
    assert outline[:, 0].min() == 10 and outline[:, 0].max() == 29 and outline[:, 1].max() == 19
