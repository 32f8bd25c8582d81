"""`traffic3d bench fuzz`: every parser of a user's input on thousands of damaged files.

Each parser starts from real files (MEVA's KPF and KRTD, the shipped cameras, lines and
configs, the ActEV scorer vectors, RoadTrack's det.txt and cameras, a run's manifest), and each
case applies one to three mutations to one of them: a number replaced by NaN, infinity, a
negative, a huge or a fractional value, a line dropped, doubled or swapped, the file cut short,
bytes flipped (not UTF-8 any more), a key renamed, garbage inserted. A parser may accept the
file or reject it with a traffic3d error of one line; anything else (another exception, a
message over several lines, a NaN in what it returned) is a failure, printed with the case.
A warning other than traffic3d's own (numpy's "overflow encountered") counts as a failure
too: it would reach the user's terminal as noise. The target is zero failures.
"""

import argparse
import json
import math
import re
import shutil
import tempfile
import time
import traceback
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from traffic3d.core.actev.files import read_activity_index, read_file_index, read_instances
from traffic3d.core.bench import add_shared
from traffic3d.core.brnocompspeed.assisted import lines_from_ground_truth
from traffic3d.core.brnocompspeed.files import read_ground_truth as read_ground_truth_brno
from traffic3d.core.brnocompspeed.files import read_system
from traffic3d.core.calibration.from_lines import calibrate
from traffic3d.core.calibration.lines_file import read_calibration_yaml, read_lines
from traffic3d.core.calibration.road_points import calibrate_points, parse_points
from traffic3d.core.errors import Traffic3dError, Traffic3dWarning
from traffic3d.core.formats.camera_yaml import read_camera_yaml
from traffic3d.core.formats.homography_yaml import load_homography
from traffic3d.core.formats.kpf import read_activities, read_geom, read_types
from traffic3d.core.formats.krtd import read_krtd
from traffic3d.core.formats.mot_detections import read_mot
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.roadtrack.files import read_cameras, read_ground_truth
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.manifest import MANIFEST, read_manifest

SPECIAL = [
    "NaN",
    "nan",
    ".inf",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0",
    "3000000000",
    "1e308",
    "2.5",
    "",
    "x",
    "true",
    "null",
    "[]",
    "{}",
]
NUMBER = re.compile(rb"-?\d+(\.\d+)?(e-?\d+)?")


@dataclass
class Target:
    """One parser, its seed files, and the file name it reads them under."""

    name: str
    parse: Callable[[Path], object]
    seeds: list[bytes]
    file_name: str


@dataclass
class Tally:
    """What one parser did with its damaged files: how many it accepted and refused, the failures (tracebacks,
    NaNs, stray warnings), and its error messages by kind."""

    accepted: int = 0
    rejected: int = 0
    failures: list[str] = field(default_factory=list)
    messages: Counter = field(default_factory=Counter)


def _head(path: Path, lines: int) -> bytes:
    with path.open("rb") as f:
        return b"".join(f.readline() for _ in range(lines))


def _manifest_seed(folder: Path) -> bytes:
    """The manifest of a small run over the synthetic pattern."""
    from traffic3d.core.runtime.config import validate_config
    from traffic3d.core.runtime.runner import run

    folder.mkdir(parents=True, exist_ok=True)
    homography = folder / "h.yaml"
    homography.write_text(
        "image_to_road: [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 1]]\nimage: {width_px: 64, height_px: 48}\n"
    )
    config = {
        "source": {"kind": "synthetic", "frames": 10, "width_px": 64, "height_px": 48},
        "detector": {"plugin": "bgsub"},
        "tracker": {"plugin": "iou"},
        "projector": {"plugin": "homography", "homography": {"homography": str(homography)}},
        "events": {"plugins": ["kinematic"]},
        "output": {"dir": str(folder / "run")},
    }
    run(validate_config(config, "bench fuzz", folder), folder / "run", force=True, quiet=True)
    return (folder / "run" / MANIFEST).read_bytes()


def _absolute_config(path: Path) -> bytes:
    """A shipped config with its relative paths made absolute, so that it parses anywhere."""
    import yaml

    def walk(value):
        if isinstance(value, dict):
            return {k: walk(v) for k, v in value.items()}
        if isinstance(value, list):
            return [walk(v) for v in value]
        if isinstance(value, str) and ("/" in value or value.endswith((".py", ".yaml"))):
            candidate = (path.parent / value).resolve()
            return str(candidate) if candidate.exists() else value
        return value

    return yaml.safe_dump(walk(yaml.safe_load(path.read_text())), sort_keys=False).encode()


FOUR_POINTS = (
    b"image: {width_px: 1280, height_px: 720}\nwrite: camera\nroad_points:\n"
    b"  - {image_px: [1014.53, 767.20], road_m: [10.0, -2.0]}\n"
    b"  - {image_px: [939.65, 326.99], road_m: [25.0, -2.0]}\n"
    b"  - {image_px: [642.24, 308.93], road_m: [25.0, 5.0]}\n"
    b"  - {image_px: [390.72, 685.14], road_m: [10.0, 5.0]}\n"
)


def _trimmed_json(path: Path, key: str, keep: int) -> bytes:
    """A JSON file with only the first `keep` entries of its list `key`, one value a line."""
    data = json.loads(read_text(path, "seed"))
    data[key] = data[key][:keep]
    return json.dumps(data, indent=1).encode()


def _trimmed_system(path: Path) -> bytes:
    data = json.loads(read_text(path, "seed"))
    data["cars"] = [
        {k: v[:12] if isinstance(v, list) else v for k, v in car.items()} for car in data["cars"][:3]
    ]
    return json.dumps(data, indent=1).encode()


def targets(shared: Path, repo: Path, folder: Path) -> list[Target]:
    """Every parser the fuzz bench damages input for, each with its real seed files (from the shared data and
    the repository's configs) and how it is called."""
    meva = shared / "data" / "meva"
    clips = sorted(p for p in meva.iterdir() if (p / "geom.yml").is_file())[:3]
    vectors = sorted((shared / "scorer-vectors").glob("v*"))
    sequences = sorted((shared / "data" / "roadtrack" / "sequences").glob("*/*"))[:3]
    configs = [_absolute_config(p) for p in sorted((repo / "configs").glob("*.yaml"))]
    cameras = [
        p.read_bytes() for p in sorted((repo / "configs" / "cameras").glob("*.yaml")) if "lines" not in p.name
    ]
    lines = [p.read_bytes() for p in sorted((repo / "configs" / "cameras").glob("*lines.yaml"))]
    homography = (
        b"image_to_road: [[0.05, 0.001, -3.0], [0.0002, -0.04, 25.0], [0.00001, 0.002, 1.0]]\n"
        b"units_per_m: 1.0\nimage: {width_px: 640, height_px: 480}\nignore_regions_px: [[0, 0, 100, 50]]\n"
    )

    def lines_to_camera(path: Path) -> object:
        return calibrate(read_lines(path))

    def points_to_camera(path: Path) -> object:
        return calibrate_points(parse_points(read_calibration_yaml(path), path))

    def brno_assisted(path: Path) -> object:
        return calibrate(lines_from_ground_truth(read_ground_truth_brno(path.parent), (1920, 1080)))

    brno = sorted((shared / "data" / "brnocompspeed").glob("session0_*"))
    brno_gt = [_trimmed_json(v / "gt_data.json", "cars", 4) for v in brno]
    brno_systems = [_trimmed_system(v / "system_dubska_optimal_calib.json.gz") for v in brno[:2]]

    def manifest(path: Path) -> object:
        return read_manifest(path.parent)

    def geom(path: Path) -> object:
        return {k: t.interpolated() for k, t in read_geom(path).items()}

    return [
        Target("kpf geom", geom, [_head(c / "geom.yml", 60) for c in clips], "geom.yml"),
        Target("kpf types", read_types, [_head(c / "types.yml", 40) for c in clips], "types.yml"),
        Target(
            "kpf activities",
            read_activities,
            [_head(c / "activities.yml", 30) for c in clips],
            "activities.yml",
        ),
        Target("krtd camera", read_krtd, [(c / "camera.krtd").read_bytes() for c in clips], "camera.krtd"),
        Target("camera yaml", read_camera_yaml, cameras, "camera.yaml"),
        Target("lines yaml (and calibration)", lines_to_camera, lines, "lines.yaml"),
        Target("homography file", load_homography, [homography], "homography.yaml"),
        Target("points yaml (and calibration)", points_to_camera, [FOUR_POINTS], "points.yaml"),
        Target(
            "brnocompspeed gt_data.json (and assisted calibration)", brno_assisted, brno_gt, "gt_data.json"
        ),
        Target("brnocompspeed system result", read_system, brno_systems, "system.json"),
        Target(
            "actev reference",
            lambda p: read_instances(p, False),
            [(v / "ref.json").read_bytes() for v in vectors],
            "ref.json",
        ),
        Target(
            "actev system output",
            lambda p: read_instances(p, True),
            [s.read_bytes() for v in vectors for s in sorted(v.glob("sys*.json"))][:6]
            or [(vectors[0] / "ref.json").read_bytes()],
            "sys.json",
        ),
        Target(
            "actev file index",
            read_file_index,
            [(v / "file-index.json").read_bytes() for v in vectors],
            "file-index.json",
        ),
        Target(
            "actev activity index",
            read_activity_index,
            [(v / "activity-index.json").read_bytes() for v in vectors],
            "activity-index.json",
        ),
        Target(
            "mot det.txt",
            lambda p: read_mot(p, "car"),
            [_head(s / "det.txt", 80) for s in sequences],
            "det.txt",
        ),
        Target(
            "roadtrack gt.txt", read_ground_truth, [_head(s / "det.txt", 80) for s in sequences], "gt.txt"
        ),
        Target(
            "roadtrack cameras.json",
            lambda p: read_cameras(p, 640, 540),
            [(shared / "data" / "roadtrack" / "cameras.json").read_bytes()],
            "cameras.json",
        ),
        Target("run config", load_config, configs, "run.yaml"),
        Target("run manifest", manifest, [_manifest_seed(folder)], MANIFEST),
    ]


def mutate(data: bytes, rng: np.random.Generator) -> bytes:
    """One to three random damages of `data`."""
    for _ in range(int(rng.integers(1, 4))):
        kind = int(rng.integers(0, 9))
        lines = data.split(b"\n")
        if kind <= 2:  # a number replaced by a special value (three times as likely: it finds most)
            numbers = list(NUMBER.finditer(data))
            if numbers:
                m = numbers[int(rng.integers(0, len(numbers)))]
                value = SPECIAL[int(rng.integers(0, len(SPECIAL)))].encode()
                data = data[: m.start()] + value + data[m.end() :]
        elif kind == 3 and len(lines) > 1:
            del lines[int(rng.integers(0, len(lines)))]
            data = b"\n".join(lines)
        elif kind == 4 and lines:
            i = int(rng.integers(0, len(lines)))
            lines.insert(i, lines[i])
            data = b"\n".join(lines)
        elif kind == 5 and len(lines) > 1:
            i, j = rng.integers(0, len(lines), 2)
            lines[i], lines[j] = lines[j], lines[i]
            data = b"\n".join(lines)
        elif kind == 6 and data:
            data = data[: int(rng.integers(0, len(data)))]
        elif kind == 7 and data:
            buf = bytearray(data)
            for _ in range(int(rng.integers(1, 4))):
                buf[int(rng.integers(0, len(buf)))] = int(rng.integers(0, 256))
            data = bytes(buf)
        else:
            at = int(rng.integers(0, len(data) + 1))
            junk = [b"\xff\xfe", b": [", b"}", b"\t", b"'", b'"', b"- ", b"{geom: }", b"\n\n", b"#"]
            data = data[:at] + junk[int(rng.integers(0, len(junk)))] + data[at:]
    return data


def _has_nan(value: object, depth: int = 0) -> bool:
    if depth > 5:
        return False
    if isinstance(value, float):
        return math.isnan(value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind == "f" and bool(np.isnan(value).any())
    if isinstance(value, dict):
        return any(_has_nan(v, depth + 1) for v in value.values())
    if isinstance(value, list | tuple):
        return any(_has_nan(v, depth + 1) for v in value[:200])
    fields = getattr(value, "__dict__", None)
    return bool(fields) and _has_nan(fields, depth + 1)


def fuzz_target(target: Target, cases: int, rng: np.random.Generator, folder: Path) -> Tally:
    """Feed one parser `cases` damaged copies of its seed files and tally what it did: a clean refusal
    (one-line error), an acceptance with no NaN let through, or a failure."""
    tally = Tally()
    case_dir = folder / re.sub(r"\W+", "-", target.name)
    case_dir.mkdir(parents=True, exist_ok=True)
    path = case_dir / target.file_name
    for case in range(cases):
        seed = target.seeds[case % len(target.seeds)]
        data = mutate(seed, rng)
        path.write_bytes(data)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # numpy's overflow notes in a user's terminal are noise
                warnings.simplefilter("default", Traffic3dWarning)
                result = target.parse(path)
        except Traffic3dError as exc:
            message = str(exc)
            if "\n" in message or not message:
                tally.failures.append(
                    f"{target.name} case {case}: a message over several lines: {message[:200]!r}"
                )
            else:
                tally.rejected += 1
                tally.messages[re.sub(r"\d+", "N", message.replace(str(case_dir), ""))[:90]] += 1
            continue
        except RecursionError:
            tally.failures.append(f"{target.name} case {case}: RecursionError")
            continue
        except Exception as exc:  # the failure this benchmark is here to find
            where = traceback.extract_tb(exc.__traceback__)[-1]
            tally.failures.append(
                f"{target.name} case {case}: {type(exc).__name__}: {str(exc)[:120]} "
                f"({Path(where.filename).name}:{where.lineno}); input kept at {_keep(path, folder, case)}"
            )
            continue
        if _has_nan(result):
            tally.failures.append(f"{target.name} case {case}: accepted with a NaN in what it returned")
        else:
            tally.accepted += 1
    return tally


def _keep(path: Path, folder: Path, case: int) -> Path:
    kept = folder / "failures" / f"{path.parent.name}-{case}-{path.name}"
    kept.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, kept)
    return kept


def bench_fuzz(shared: Path, out: Path | None, cases: int = 1000, seed: int = 0) -> dict:
    """Fuzz every parser with `cases` damaged files each; the counts, and every failure."""
    repo = Path(__file__).resolve().parents[2]
    rng = np.random.default_rng(seed)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="traffic3d-fuzz-") as scratch:
        folder = out or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        report: dict = {"cases_per_parser": cases, "seed": seed, "parsers": {}}
        failures: list[str] = []
        for target in targets(shared, repo, folder / "seeds"):
            tally = fuzz_target(target, cases, rng, folder)
            report["parsers"][target.name] = {
                "accepted": tally.accepted,
                "rejected_one_line": tally.rejected,
                "failures": len(tally.failures),
                "commonest_rejections": dict(tally.messages.most_common(3)),
            }
            failures += tally.failures
    report["cases"] = cases * len(report["parsers"])
    report["failures"] = len(failures)
    report["failure_cases"] = failures[:50]
    report["seconds"] = round(time.perf_counter() - started, 1)
    if out is not None:
        (out / "fuzz.json").write_text(json.dumps(report, indent=2))
    return report


HELP = "every input parser on thousands of damaged files: zero tracebacks"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench fuzz`."""
    add_shared(parser, "the shared data folder (the seeds)")
    parser.add_argument("-o", "--output", type=Path, help="keep the cases and fuzz.json here")
    parser.add_argument("--cases", type=int, default=1000, help="damaged files per parser")
    parser.add_argument("--seed", type=int, default=0)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench fuzz` with the parsed arguments; returns the exit code."""
    print(json.dumps(bench_fuzz(args.shared, args.output, args.cases, args.seed), indent=2))
    return 0
