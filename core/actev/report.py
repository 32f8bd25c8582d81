"""Write a score the way the official scorer lays it out, plus `scores.json` and DET plots.

CSV files are `|`-separated, rows sorted field by field as strings, floats written as Python reprs and a
missing value as `None`, like the official scorer's.
"""

import json
from pathlib import Path

from traffic3d.core.actev.det_plot import draw_det
from traffic3d.core.actev.scoring import ScoreResult


def _text(value) -> str:
    return "None" if value is None else repr(value) if isinstance(value, float) else str(value)


def _write_rows(path: Path, header: str, rows: list[str]) -> None:
    ordered = sorted(rows, key=lambda row: row.split("|"))  # field by field, as the scorer sorts
    path.write_text("\n".join([header, *ordered]) + "\n")


def write_report(result: ScoreResult, out: Path) -> None:
    """Write a score's files into `out` as the official scorer names and formats them: scores_by_activity.csv,
    scores_aggregated.csv, scores_by_activity_and_threshold.csv, alignment.csv, pair_metrics.csv, scores.json
    (the headline numbers) and the DET plots."""
    out.mkdir(parents=True, exist_ok=True)
    by_activity = [f"{a}|{m}|{_text(v)}" for a, r in result.activities.items() for m, v in r.metrics.items()]
    _write_rows(out / "scores_by_activity.csv", "activity|metric_name|metric_value", by_activity)
    _write_rows(
        out / "scores_aggregated.csv",
        "metric_name|metric_value",
        [f"{m}|{_text(v)}" for m, v in result.aggregated.items()],
    )
    thresholds = []
    for a, r in result.activities.items():
        for p in r.points:
            t = _text(round(p.threshold, 5))
            for name, value in (
                ("p_miss", p.p_miss),
                ("rfa", p.rfa),
                ("tfa", p.tfa),
                ("tfa_denom", p.tfa_denom),
                ("tfa_numer", p.tfa_numer),
            ):
                thresholds.append(f"{a}|{t}|{name}|{_text(value)}")
    _write_rows(
        out / "scores_by_activity_and_threshold.csv",
        "activity|score_threshold|metric_name|metric_value",
        thresholds,
    )
    alignment = []
    for a, r in result.activities.items():
        for kind, ref, sys, conf, sim, cong in r.alignment:
            components = "None" if cong is None else json.dumps({"presenceconf_congruence": cong})
            alignment.append(f"{a}|{kind}|{_text(ref)}|{_text(sys)}|{_text(conf)}|{_text(sim)}|{components}")
    _write_rows(
        out / "alignment.csv",
        "activity|alignment|ref|sys|sys_presenceconf_score|kernel_similarity|kernel_components",
        alignment,
    )
    pairs = []
    for a, r in result.activities.items():
        for ref, sys, inter, uni, fa, miss in r.pairs:
            for name, value in (
                ("temporal_fa", fa),
                ("temporal_intersection", inter),
                ("temporal_intersection-over-union", None),
                ("temporal_miss", miss),
                ("temporal_union", uni),
            ):
                pairs.append(f"{a}|{ref}|{sys}|{name}|{_text(value)}")
    _write_rows(out / "pair_metrics.csv", "activity|ref|sys|metric_name|metric_value", pairs)
    (out / "scores.json").write_text(json.dumps(summary(result), indent=2))
    for kind in ("rfa", "tfa"):
        draw_det(result, kind, out / f"DET_{kind.upper()}.png")


def summary(result: ScoreResult) -> dict:
    """The headline numbers: at the lowest threshold (every detection) and the standard targets."""
    activities = {}
    for name, r in result.activities.items():
        last = r.points[-1] if r.points else None
        activities[name] = {
            "n_ref": r.n_ref,
            "n_sys": r.n_sys,
            "p_miss": 1.0 if last is None else last.p_miss,
            "rfa": 0.0 if last is None else last.rfa,
            "tfa": 0.0 if last is None else last.tfa,
            "p_miss@0.1rfa": r.metrics["p_miss@0.1rfa"],
            "p_miss@1rfa": r.metrics["p_miss@1rfa"],
            "nAUDC@0.2tfa": r.metrics["nAUDC@0.2tfa"],
        }
    keys = ["p_miss", "rfa", "tfa", "p_miss@0.1rfa", "p_miss@1rfa", "nAUDC@0.2tfa"]
    mean = {}
    for key in keys:
        values = [v for a in activities.values() if (v := a[key]) is not None]
        mean[key] = sum(values) / len(values) if values else None
    return {"protocol": result.protocol, "minutes": result.minutes, "activities": activities, "mean": mean}


def format_summary(data: dict) -> str:
    """The scores of a `summary` as the table the CLI prints."""
    lines = [
        f"{'activity':<24} {'n_ref':>6} {'n_sys':>6} {'p_miss':>7} {'rfa':>7} {'tfa':>7} {'p_miss@0.1rfa':>14} {'nAUDC@0.2tfa':>13}"
    ]
    rows = [*data["activities"].items(), ("mean", data["mean"])]
    for name, a in rows:

        def f(key, a=a):
            value = a.get(key)
            return "-" if value is None else f"{value:.3f}"

        lines.append(
            f"{name:<24} {a.get('n_ref', ''):>6} {a.get('n_sys', ''):>6} {f('p_miss'):>7} {f('rfa'):>7} {f('tfa'):>7} {f('p_miss@0.1rfa'):>14} {f('nAUDC@0.2tfa'):>13}"
        )
    return "\n".join(lines)
