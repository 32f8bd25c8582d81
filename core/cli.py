"""The `traffic3d` command line.

    traffic3d run CONFIG [-o RUN_DIR] [--set k=v ...] [--force]
    traffic3d run --resume RUN_DIR
    traffic3d rerun RUN_DIR --from {tracker,projector,events} -o NEW_RUN_DIR [--set k=v ...]
    traffic3d plugins
    traffic3d inspect RUN_DIR
    traffic3d score --ref R --sys S --file-index F --activity-index A [--protocol P] -o OUT
    traffic3d bench overhead [-o OUT]

User errors print one line on stderr and exit with code 2; a run stopped by a signal exits
with 128 + the signal's number after closing its logs.
"""

import argparse
import importlib
import json
import os
import sys
import warnings
from pathlib import Path

from traffic3d.core import __version__
from traffic3d.core.actev.report import format_summary
from traffic3d.core.bench import BENCHES
from traffic3d.core.errors import ConfigError, Traffic3dError
from traffic3d.core.runtime.config import load_config, paths_from
from traffic3d.core.runtime.inspect import inspect_run
from traffic3d.core.runtime.interrupts import RunInterrupted
from traffic3d.core.runtime.manifest import Manifest
from traffic3d.core.runtime.plugin_listing import describe_plugins
from traffic3d.core.runtime.runner import rerun, resume, run


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="traffic3d",
        description="Traffic events (turns, U-turns, starts, stops, stopped vehicles, near misses, "
        "collisions) from fixed-camera video, by kinematic rules on the road plane: run a config, "
        "resume or rerun a run, inspect it, render it, score it, calibrate a camera, benchmark.",
    )
    parser.add_argument("--version", action="version", version=f"traffic3d {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)

    p = commands.add_parser("run", help="run a config through the whole chain")
    p.add_argument("config", nargs="?", type=Path, help="the run config (YAML)")
    p.add_argument("-o", "--output", type=Path, help="the run directory (default: output.dir)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--force", action="store_true", help="replace a run already in the directory")
    p.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue a killed run")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    p.add_argument("--inputs", nargs="+", metavar="GLOB", help="one run per matching file, in OUTPUT/<stem>")
    p.add_argument(
        "--engine", choices=["local", "ray"], default="local", help="--inputs: in turn, or as Ray tasks"
    )
    p.add_argument("--workers", type=int, help="--engine ray: the local Ray's CPUs (default: all)")

    p = commands.add_parser("rerun", help="recompute the stages from one on, from a run's logs")
    p.add_argument("run_dir", type=Path)
    p.add_argument("--from", dest="from_stage", required=True, choices=["tracker", "projector", "events"])
    p.add_argument("-o", "--output", type=Path, help="the new run directory (default: RUN_DIR-<stage>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--force", action="store_true")
    p.add_argument(
        "--engine",
        choices=["local", "ray"],
        default="local",
        help="an archive's runs: in turn, or as Ray tasks",
    )
    p.add_argument("--workers", type=int, help="--engine ray: the local Ray's CPUs (default: all)")

    commands.add_parser("plugins", help="list the plugins, their stage and settings")

    p = commands.add_parser(
        "calibrate", help="a camera from hand-labelled lines, or from a run's traffic (--auto RUN_DIR)"
    )
    p.add_argument("lines", type=Path, nargs="?", help="the labelled lines (YAML)")
    p.add_argument(
        "--auto",
        type=Path,
        metavar="RUN_DIR|VIDEO",
        help="calibrate from a run's tracks (or a video's, tracked first)",
    )
    p.add_argument("--minutes", type=float, default=5.0, help="--auto: minutes of the run's traffic to use")
    p.add_argument("--level", action="store_true", help="--auto: the camera has no roll (horizon level)")
    p.add_argument(
        "--known",
        action="append",
        default=[],
        metavar="X1,Y1,X2,Y2=METRES",
        help="--auto: two road points of the frame and their distance, for the scale (repeatable)",
    )
    p.add_argument(
        "--lane-width-m",
        type=float,
        default=3.5,
        help="--auto: the lane width that fixes the scale without --known or vehicle boxes",
    )
    p.add_argument(
        "--fleet-width-m",
        type=float,
        default=1.8,
        help="--auto: the local fleet's car width (1.8 m in Europe, 1.9 m in the US) that fixes "
        "the scale from the vehicles' boxes without --known",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="the camera file to write (YAML)")
    p.add_argument("--frame", type=Path, help="an image, or a video (with --frame-index), to draw over")
    p.add_argument("--frame-index", type=int, default=0)
    p.add_argument("--show", type=Path, help="write the grid and the segments over the frame to this PNG")
    p.add_argument(
        "--range",
        dest="show_range_m",
        type=float,
        default=60.0,
        help="metres of road the grid covers, from the nearest road in view",
    )

    p = commands.add_parser(
        "demo", help="the whole chain on the synthetic intersection, scored (no network, weights or data)"
    )
    p.add_argument("-o", "--output", type=Path, default=Path("runs/demo"))
    p.add_argument("--scenario", default="intersection")
    p.add_argument("--size", default="1280x720")
    p.add_argument("--no-render", action="store_true", help="skip the rendered video")

    p = commands.add_parser(
        "models",
        help="model files: list them, fetch one",
        description="Model files live in $TRAFFIC3D_MODELS, else ~/.cache/traffic3d/models "
        "($XDG_CACHE_HOME/traffic3d/models); a plugin's model setting names any other file.",
    )
    models = p.add_subparsers(dest="models_command", required=True)
    models.add_parser("list", help="the known models and where they are looked for")
    m = models.add_parser("fetch", help="download a known model with its SHA-256 checked")
    m.add_argument("name")
    m.add_argument("--dir", type=Path, help="where to put it (default: the models directory)")
    m.add_argument("--url", help="download from here instead (the checksum is still checked)")

    p = commands.add_parser("render", help="draw a run over its video, with a bird's-eye view")
    p.add_argument("run_dir", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True, help="the video to write (.mp4)")
    p.add_argument("--frames", help="A:B, the span to draw (B exclusive)")

    p = commands.add_parser("synth", help="render a synthetic scene with its camera and exact truth")
    p.add_argument("output", type=Path)
    p.add_argument(
        "--scenario",
        default="intersection",
        help="straight, left_turn, right_turn, u_turn, stop, start, rear_end, t_bone, near_miss, intersection",
    )
    p.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT")

    p = commands.add_parser("score", help="ActEV metrics of a system output against a reference")
    p.add_argument("--ref", type=Path, required=True)
    p.add_argument("--sys", type=Path, required=True)
    p.add_argument("--file-index", type=Path, required=True)
    p.add_argument("--activity-index", type=Path, required=True)
    p.add_argument("--protocol", default="ActEV19_AD_V2", choices=["ActEV19_AD_V2", "ActEV_SDL_V2"])
    p.add_argument("-o", "--output", type=Path, required=True)

    p = commands.add_parser("serve", help="the operator's web page over a run (live or finished)")
    p.add_argument(
        "target",
        type=Path,
        help="a run directory, a run config (run while served), an archive or a fleet file",
    )
    p.add_argument("--host", default="127.0.0.1", help="bind here (default: this machine only)")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--token", help="required of every request; made and printed when --host is not local")
    p.add_argument("--alerts", type=Path, help="webhook rules per event type (YAML)")
    p.add_argument("--force", action="store_true", help="a config: replace a run already in its directory")

    p = commands.add_parser("fleet", help="many cameras at once, each camera's chain a Ray actor")
    p.add_argument("fleet", type=Path, help="the fleet file (YAML): archive, base config, cameras, engine")
    p.add_argument("--address", help="join this Ray cluster instead of starting a local one")
    p.add_argument("--quiet", action="store_true", help="no progress lines")

    p = commands.add_parser(
        "query",
        help="SQL (DuckDB) over every run of an archive folder",
        description="Views: runs, frames, detections, tracks, ground, events (each with run_id and camera).",
    )
    p.add_argument("archive", type=Path, help="a folder of run directories, at any depth")
    p.add_argument("sql", help='e.g. "SELECT camera, event_type, count(*) FROM events GROUP BY ALL"')
    p.add_argument("--format", choices=["table", "csv", "json"], default="table")

    p = commands.add_parser("inspect", help="what a run directory holds")
    p.add_argument("run_dir", type=Path)
    p.add_argument("--json", action="store_true", help="print JSON")

    p = commands.add_parser(
        "bench",
        help="benchmarks that print their figures",
        description="Each benchmark has its own options: traffic3d bench NAME --help.",
    )
    p.add_argument("name", choices=sorted(BENCHES), metavar="NAME", help=", ".join(sorted(BENCHES)))
    p.add_argument("options", nargs=argparse.REMAINDER, help="the benchmark's own options")
    return parser


def _summary(manifest: Manifest, run_dir: Path) -> str:
    counts = ", ".join(f"{k} {v}" for k, v in manifest.counts.items())
    fps = manifest.frames / manifest.seconds if manifest.seconds else 0.0
    text = f"{run_dir}: {manifest.status.value}, {manifest.frames} frames in {manifest.seconds:.2f} s ({fps:.0f} fps); {counts}"
    r = manifest.runtime
    if "latency_p50_s" in r:
        text += f"; latency p50 {r['latency_p50_s']:.3f} s, p95 {r['latency_p95_s']:.3f} s, max {r['latency_max_s']:.3f} s"
    if r.get("stream_gap_count"):
        text += f"; {r['stream_gap_count']} gaps in the source (see the manifest)"
    if r.get("dropped_frames") or r.get("failed_frames"):
        text += f"; dropped {r.get('dropped_frames', 0)}, failed {r.get('failed_frames', 0)} frames"
    return text


def _cmd_run(args: argparse.Namespace) -> int:
    if args.resume is not None:
        if args.config is not None or args.overrides:
            raise ConfigError("--resume takes only the run directory (its config is in the manifest)")
        manifest = resume(args.resume)
        print(_summary(manifest, args.resume))
        return 0
    if args.config is None:
        raise ConfigError("run needs a CONFIG (or --resume RUN_DIR)")
    if args.inputs:
        from traffic3d.core.fleet.batch import run_inputs

        if args.output is None:
            raise ConfigError("run --inputs needs -o OUTPUT (one run directory per input inside it)")
        for result in run_inputs(
            args.config, args.inputs, args.output, args.overrides, args.engine, args.workers
        ):
            print(f"{result['run_dir']}: {result['status']}, {result['frames']} frames")
        return 0
    loaded = load_config(args.config, args.overrides)
    run_dir = args.output or loaded.config.output.dir
    if run_dir is None:
        raise ConfigError(f"{args.config}: no output.dir in the config; give -o RUN_DIR")
    manifest = run(loaded, run_dir, force=args.force, quiet=args.quiet)
    print(_summary(manifest, run_dir))
    return 0


def _cmd_rerun(args: argparse.Namespace) -> int:
    holds_runs = args.run_dir.is_dir() and any(args.run_dir.rglob("manifest.json"))
    if not (args.run_dir / "manifest.json").is_file() and holds_runs:
        from traffic3d.core.fleet.batch import rerun_archive

        if args.output is None:
            raise ConfigError("rerun of an archive needs -o OUTPUT (one run directory per run inside it)")
        results = rerun_archive(
            args.run_dir, args.from_stage, args.output, args.overrides, args.engine, args.workers
        )
        for result in results:
            print(f"{result['run_dir']}: {result['status']}, {result['frames']} frames")
        return 0
    out = args.output or args.run_dir.with_name(f"{args.run_dir.name}-{args.from_stage}")
    manifest = rerun(args.run_dir, args.from_stage, out, args.overrides, force=args.force)
    print(_summary(manifest, out))
    return 0


def _cmd_plugins(_args: argparse.Namespace) -> int:
    from traffic3d.core.runtime.config import StageConfig

    workers = StageConfig.model_fields["workers"]
    print(f"detector.workers: int = {workers.default}  {workers.description} (any detector plugin)")
    for entry in describe_plugins():
        print(f"{entry['name']}  [{', '.join(entry['stages']) or 'no stage'}]  ({entry['origin']})")
        if entry.get("error"):
            print(f"    cannot load: {entry['error']}")
        for field in entry["fields"]:
            print(f"    {field['name']}: {field['type']} = {field['default']}  {field['description']}")
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from traffic3d.core.tools.calibrate import run_calibrate, run_calibrate_auto

    if (args.lines is None) == (args.auto is None):
        raise ConfigError("calibrate needs either a lines file or --auto RUN_DIR")
    if args.auto is not None:
        report = run_calibrate_auto(
            args.auto,
            args.output,
            args.frame,
            args.frame_index,
            args.show,
            args.minutes,
            args.level,
            args.known,
            args.lane_width_m,
            args.show_range_m,
            fleet_width_m=args.fleet_width_m,
        )
    else:
        report = run_calibrate(
            args.lines, args.output, args.frame, args.frame_index, args.show, args.show_range_m
        )
    print(json.dumps(report, indent=1))
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from traffic3d.core.serve.server import serve

    serve(args.target, args.host, args.port, args.token, args.alerts, args.force)
    return 0


def _cmd_fleet(args: argparse.Namespace) -> int:
    from traffic3d.core.fleet.runner import run_fleet

    result = run_fleet(args.fleet, args.address, args.quiet)
    for name, camera in result["cameras"].items():
        detail = camera.get("error") or f"{camera['frames']} frames at {camera['fps']} fps"
        print(f"{name}: {camera['status']}, {detail}")
    print(
        f"fleet: {len(result['cameras'])} cameras, {result['total_frames']} frames in {result['seconds']} s; {args.fleet}"
    )
    failed = [c for c in result["cameras"].values() if c["status"] == "failed"]
    return 1 if failed else 0


def _cmd_query(args: argparse.Namespace) -> int:
    from traffic3d.core.archive.printing import print_rows
    from traffic3d.core.archive.query import query

    columns, rows = query(args.archive, args.sql)
    print_rows(columns, rows, args.format)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from traffic3d.core.synth.world import parse_size
    from traffic3d.core.tools.demo import run_demo

    data = run_demo(args.output, args.scenario, parse_size(args.size), render=not args.no_render)
    print(format_summary(data))
    activities = data["activities"].values()
    true = sum(int(a.get("n_ref") or 0) for a in activities)
    found = sum(round(int(a.get("n_ref") or 0) * (1 - (a.get("p_miss") or 0))) for a in activities)
    reported = sum(int(a.get("n_sys") or 0) for a in activities)
    print(f"demo: {found} of the {true} true events found; {reported} events reported in all")
    print(
        f"demo: {data['scenario']}, {data['frames']} frames, chain at {data['chain_fps']} fps, {data['seconds']} s in all"
    )
    print(f"demo: run, scores and demo.mp4 (video with bird's-eye view) in {data['out']}")
    return 0


def _cmd_models(args: argparse.Namespace) -> int:
    from traffic3d.core.models.store import MODELS, fetch, models_dir

    if args.models_command == "list":
        for m in MODELS.values():
            path = models_dir() / m.filename
            print(
                f"{m.name}: {m.filename}, {m.size_bytes} bytes, sha256 {m.sha256[:16]}..., {m.licence}; {'present' if path.is_file() else 'absent'} at {path}"
            )
        return 0
    path = fetch(args.name, args.dir, args.url)
    print(f"{args.name}: {path}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from traffic3d.core.tools.render import render_run

    frames = render_run(args.run_dir, args.output, args.frames)
    print(f"{args.output}: {frames} frames")
    return 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from traffic3d.core.synth.world import parse_size, synthesize

    result = synthesize(args.scenario, args.output, parse_size(args.size))
    print(f"{result.out_dir}: {args.scenario}, {result.frames} frames, {result.events} true events")
    return 0


def _cmd_score(args: argparse.Namespace) -> int:
    from traffic3d.core.actev.files import read_activity_index, read_file_index, read_instances
    from traffic3d.core.actev.report import summary, write_report
    from traffic3d.core.actev.scoring import score

    refs, _ = read_instances(args.ref, system=False)
    systems, files = read_instances(args.sys, system=True)
    result = score(
        refs,
        systems,
        read_file_index(args.file_index),
        read_activity_index(args.activity_index),
        args.protocol,
        files,
    )
    write_report(result, args.output)
    print(format_summary(summary(result)))
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    info = inspect_run(args.run_dir)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(
        f"{info['run_dir']}: {info['status']}, {info['frames']} frames, committed through frame {info['committed_frame']}"
    )
    for log, entry in info["logs"].items():
        print(
            f"  {log}.arrow  stage {entry['stage']}  {entry['records']} records  {entry['bytes']} bytes  config {entry['config_hash']}"
        )
        for line in entry["schema"]:
            print(f"      {line}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    """A benchmark's own parser and entry point, from its module (`core/bench/<name>.py`)."""
    module = importlib.import_module(f"traffic3d.core.bench.{BENCHES[args.name]}")
    parser = argparse.ArgumentParser(prog=f"traffic3d bench {args.name}", description=module.HELP)
    module.add_arguments(parser)
    options = parser.parse_args(args.options)
    if getattr(options, "overrides", None):
        options.overrides = paths_from(options.overrides, Path.cwd())
    return module.main(options)


COMMANDS = {
    "run": _cmd_run,
    "rerun": _cmd_rerun,
    "plugins": _cmd_plugins,
    "inspect": _cmd_inspect,
    "bench": _cmd_bench,
    "score": _cmd_score,
    "synth": _cmd_synth,
    "render": _cmd_render,
    "demo": _cmd_demo,
    "models": _cmd_models,
    "calibrate": _cmd_calibrate,
    "query": _cmd_query,
    "fleet": _cmd_fleet,
    "serve": _cmd_serve,
}


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"traffic3d: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if getattr(args, "overrides", None):  # a path typed on the command line means the working directory
        args.overrides = paths_from(args.overrides, Path.cwd())
    warnings.formatwarning = _one_line_warning
    try:
        return COMMANDS[args.command](args)
    except BrokenPipeError:
        # the reader went away (`inspect --json | head`): stop quietly, as Unix tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except RunInterrupted as exc:
        print(f"traffic3d: {exc}", file=sys.stderr)
        return 128 + exc.signum
    except Traffic3dError as exc:
        print(f"traffic3d: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("traffic3d: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # an output that cannot be written: read-only, a file, a full disk
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"traffic3d: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
