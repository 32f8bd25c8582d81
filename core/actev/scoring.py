"""The NIST ActEV activity-detection metrics, as the official scorer (v0.5.8) computes them.

Specification: `docs/actev-metrics.md` in the shared folder; every number of the official
scorer's outputs on the shared test vectors is reproduced, quirks included:
* the 1-second overlap rule uses the first file's frame rate for every file;
* ActEV19_AD_V2's short-instance exception tests the system instance's length, SDL_V2 the
  reference's;
* confidence normalisation for matching is global over all system instances kept by the
  no-score filter, scored activities or not;
* the no-reference time (the Tfa denominator) is counted on frames [0, N_f), N_f being the
  number of selected frames, not on the selected frames themselves; the "v1" numerator uses the
  scorer's no-reference signal, whose closing key at N_f sorts before any reference that lies
  beyond N_f, so that after such a reference the signal stays on (vector v5);
* `p_miss@X` is 1.0 left of the first DET point while AUDC interpolates from (0, 1).
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from traffic3d.core.actev.files import FileEntry, Instance
from traffic3d.core.actev.signals import Segments, duration, inside, intersect, subtract, union
from traffic3d.core.errors import FormatError

_STEPS = [1, *[round(1 - 0.05 * k, 2) for k in range(1, 20)]]  # 1, 0.95, ..., 0.05
TARGETS_AD = [*_STEPS, 0.03, 0.01]
AUDC_LIMITS = [0.01, 0.02, 0.03, 0.04, 0.05, *sorted(s for s in _STEPS if s >= 0.1)]
EXACT = 1e-10


@dataclass(frozen=True)
class Protocol:
    """A scoring protocol's rules: whose length decides the short-instance overlap rule, which Tfa numerator
    it counts, and its target false-alarm rates."""

    name: str
    short_rule: str  # "sys" or "ref": whose short duration switches to the ratio rule
    tfa: str  # "v1" or "v2" numerator
    targets: tuple[float, ...]


PROTOCOLS = {
    "ActEV19_AD_V2": Protocol("ActEV19_AD_V2", "sys", "v1", tuple(TARGETS_AD)),
    "ActEV_SDL_V2": Protocol("ActEV_SDL_V2", "ref", "v2", tuple([*TARGETS_AD, 0.04, 0.02])),
}


@dataclass
class DetPoint:
    """One point of an activity's DET curve: at a confidence threshold, Pmiss, Rfa (false alarms a minute),
    Tfa (with its numerator and denominator in frames) and the weighted Pmiss."""

    threshold: float
    p_miss: float
    rfa: float
    tfa: float | None
    tfa_numer: int
    tfa_denom: int
    w_p_miss: float


@dataclass
class ActivityResult:
    """Everything scored for one activity: its counts, DET curve, metrics, alignment rows, matched pairs'
    measures and n-MIDE values."""

    name: str
    n_ref: int
    n_sys: int
    points: list[DetPoint]
    metrics: dict[str, float | int | None]
    alignment: list[
        tuple
    ]  # (kind, ref id | None, sys id | None, conf | None, similarity | None, congruence | None)
    pairs: list[tuple]  # (ref id, sys id, intersection, union, fa, miss)
    n_mide_values: list[float] = field(default_factory=list)
    n_mide_rejected: int = 0


@dataclass
class ScoreResult:
    """A whole scoring: the protocol, the minutes scored, each activity's result and the metrics averaged over
    activities."""

    protocol: str
    minutes: float
    activities: dict[str, ActivityResult]
    aggregated: dict[str, float | int | None]


def _allowed(protocol: Protocol, sys: Segments, ref: Segments, fps: float) -> bool:
    overlap = duration(intersect(sys, ref))
    if overlap == 0:
        return False
    short = duration(sys) if protocol.short_rule == "sys" else duration(ref)
    if short < fps:
        return overlap / duration(ref) >= 0.5
    return overlap >= fps


def _filter(instances: list[Instance], index: dict[str, FileEntry], what: str) -> list[Instance]:
    kept = []
    for instance in instances:
        if instance.file not in index:
            raise FormatError(
                f"{what} activity ({instance.activity} {instance.activity_id}) names file {instance.file!r}, which is not in the file index"
            )
        if inside(instance.segments, index[instance.file].selected):
            kept.append(instance)
    return kept


def _v2_excess(sys_spans: list[Segments], ref_spans: list[Segments]) -> int:
    """Sum over frames of max(0, systems covering - references covering)."""
    events: dict[int, int] = {}
    for spans, sign in ((sys_spans, 1), (ref_spans, -1)):
        for span in spans:
            for start, end in span:
                events[start] = events.get(start, 0) + sign
                events[end] = events.get(end, 0) - sign
    total, level, previous = 0, 0, None
    for frame in sorted(events):
        if previous is not None and level > 0:
            total += level * (frame - previous)
        level += events[frame]
        previous = frame
    return total


_FOREVER = 2**62


def _scorer_nonref_signal(merged_refs: Segments, n_frames: int) -> Segments:
    """The complement of the references as the official scorer builds it: on at 0, off at each
    reference start, on at each end, off at N_f, each key set in that order, then read in frame
    order; a signal left on runs on past the last key."""
    keys: dict[int, int] = {0: 1}
    for ref_start, ref_end in merged_refs:
        keys[ref_start] = 0
        keys[ref_end] = 1
    keys[n_frames] = 0
    segments: Segments = []
    start: int | None = None
    for frame in sorted(keys):
        if keys[frame] == 1 and start is None:
            start = frame
        elif keys[frame] == 0 and start is not None:
            if frame > start:
                segments.append((start, frame))
            start = None
    if start is not None:
        segments.append((start, _FOREVER))
    return segments


def _lookup(xs: list[float], ys: list[float], target: float, default: float | None = 1.0):
    if not xs or xs[0] > target:
        return default
    exact = [i for i, x in enumerate(xs) if abs(x - target) < EXACT]
    if exact:
        return ys[exact[-1]]
    below = [i for i, x in enumerate(xs) if x < target]
    i = below[-1]
    if i + 1 < len(xs):
        x1, y1, x2, y2 = xs[i], ys[i], xs[i + 1], ys[i + 1]
        return y1 + (y2 - y1) * (target - x1) / (x2 - x1)
    return ys[-1]


def _audc(xs: list[float], ys: list[float], limit: float) -> float:
    if not xs:
        return limit
    prev_x, prev_y = 0.0, 1.0
    area = 0.0
    used = 0
    for x, y in zip(xs, ys, strict=True):
        if x > limit:
            break
        used += 1
        if x == 0:
            prev_x, prev_y = 0.0, y
            continue
        area += (x - prev_x) * (prev_y + y) / 2
        prev_x, prev_y = x, y
    if used == len(xs):
        area += prev_y * (limit - prev_x)
    elif prev_x == limit:
        pass
    else:
        next_x, next_y = xs[used], ys[used]
        y_star = prev_y + (next_y - prev_y) * (limit - prev_x) / (next_x - prev_x)
        area += (limit - prev_x) * (prev_y + y_star) / 2
    return area


def score(
    refs: list[Instance],
    systems: list[Instance],
    index: dict[str, FileEntry],
    activities: list[str],
    protocol_name: str = "ActEV19_AD_V2",
    system_files: list[str] | None = None,
) -> ScoreResult:
    """Score system instances against reference instances over the files of `index` for `activities`, as the
    official scorer does under `protocol_name`; the activities with no reference instance are left out, as
    there. `system_files`, the files the system says it processed, must be the index's."""
    if protocol_name not in PROTOCOLS:
        raise FormatError(f"unknown protocol {protocol_name!r} (known: {', '.join(PROTOCOLS)})")
    protocol = PROTOCOLS[protocol_name]
    if not index:
        raise FormatError("the file index names no file")
    if system_files is not None and sorted(system_files) != sorted(index):
        raise FormatError(
            f"the system output processed {sorted(system_files)}, the file index names {sorted(index)}"
        )
    refs = _filter(refs, index, "reference")
    systems = _filter(systems, index, "system")
    fps = next(iter(index.values())).framerate
    minutes = sum(duration(e.selected) / e.framerate for e in index.values()) / 60
    confs = [s.presence for s in systems]
    low, high = (min(confs), max(confs)) if confs else (0.0, 0.0)

    def congruence(conf: float) -> float:
        return 1.0 if len(confs) <= 1 or high == low else (conf - low) / (high - low)

    scored = [a for a in activities if any(r.activity == a for r in refs)]
    results = {}
    for name in scored:
        results[name] = _score_activity(name, protocol, refs, systems, index, fps, minutes, congruence)
    return ScoreResult(protocol_name, minutes, results, _aggregate(results))


def _score_activity(name, protocol, refs, systems, index, fps, minutes, congruence) -> ActivityResult:
    a_refs = [r for r in refs if r.activity == name]
    a_sys = [s for s in systems if s.activity == name]
    matched, false_alarms, alignment = _align_files(protocol, a_refs, a_sys, index, fps, congruence)
    points = _det_points(protocol, matched, false_alarms, a_refs, index, minutes)
    pairs, n_mide_by_pair, rejected = _pair_measures(matched, index)
    metrics = _metrics(protocol, points, n_mide_by_pair, rejected)
    values = [v for _, v in n_mide_by_pair.values()]
    return ActivityResult(name, len(a_refs), len(a_sys), points, metrics, alignment, pairs, values, rejected)


def _align_files(
    protocol, a_refs, a_sys, index, fps, congruence
) -> tuple[list[tuple[Instance, Instance]], list[Instance], list[tuple]]:
    """One activity's instances aligned file by file: the (system, reference) pairs matched,
    the false alarms, and the alignment rows (CD, FA and MD) of the scorer's alignment.csv."""
    alignment: list[tuple] = []
    matched: list[tuple[Instance, Instance]] = []
    false_alarms: list[Instance] = []
    for file in index:
        f_refs = [r for r in a_refs if r.file == file]
        f_sys = [s for s in a_sys if s.file == file]
        matched_here, fa_here, missed = _align(protocol, f_refs, f_sys, fps, congruence)
        matched += matched_here
        false_alarms += fa_here
        for sys_i, ref_i in matched_here:
            c = congruence(sys_i.presence)
            alignment.append(("CD", ref_i.activity_id, sys_i.activity_id, sys_i.presence, 1 + c, c))
        for sys_i in fa_here:
            alignment.append(("FA", None, sys_i.activity_id, sys_i.presence, None, None))
        for ref_i in missed:
            alignment.append(("MD", ref_i.activity_id, None, None, None, None))
    return matched, false_alarms, alignment


def _det_points(protocol, matched, false_alarms, a_refs, index, minutes) -> list[DetPoint]:
    """The DET curve: one point a distinct system confidence, highest first, each counting the
    detections and false alarms at or above it."""
    # no-reference time per file on frames [0, N_f): the scorer's own domain (quirk 4)
    nonref_signal, nr = {}, 0
    for file, entry in index.items():
        n_frames = duration(entry.selected)
        merged = union([r.segments for r in a_refs if r.file == file])
        nr += duration(subtract([(0, n_frames)], merged))
        nonref_signal[file] = _scorer_nonref_signal(merged, n_frames)
    aligned = [(s, True) for s, _ in matched] + [(s, False) for s in false_alarms]
    n_ref = len(a_refs)
    points = []
    for t in sorted({s.presence for s, _ in aligned}, reverse=True):
        cd = sum(1 for s, hit in aligned if hit and s.presence >= t)
        fa = sum(1 for s, hit in aligned if not hit and s.presence >= t)
        above = [s for s, _ in aligned if s.presence >= t]
        if protocol.tfa == "v1":
            numer = sum(duration(intersect(s.segments, nonref_signal[s.file])) for s in above)
        else:
            numer = sum(
                _v2_excess(
                    [s.segments for s in above if s.file == f], [r.segments for r in a_refs if r.file == f]
                )
                for f in index
            )
        misses = n_ref - cd
        points.append(
            DetPoint(
                t,
                misses / n_ref,
                fa / minutes,
                numer / nr if nr else None,
                numer,
                nr,
                (misses + 8) / (misses + cd + 10),
            )
        )
    return points


def _pair_measures(matched, index) -> tuple[list[tuple], dict[int, tuple[float, float]], int]:
    """Each matched pair's temporal measures: the pair_metrics rows (ref id, sys id,
    intersection, union, extra, miss), each pair's n-MIDE by its system instance (with its
    confidence), and how many pairs n-MIDE rejects (a reference as long as nothing, or as its file)."""
    pairs = []
    n_mide_by_pair = {}
    rejected = 0
    for sys_i, ref_i in matched:
        ref_len = duration(ref_i.segments)
        n_file = duration(index[ref_i.file].selected)
        if ref_len == 0 or n_file - ref_len == 0:
            rejected += 1
            continue
        miss = duration(subtract(ref_i.segments, sys_i.segments))
        extra = duration(subtract(sys_i.segments, ref_i.segments))
        n_mide_by_pair[id(sys_i)] = (sys_i.presence, miss / ref_len + extra / (n_file - ref_len))
        inter = duration(intersect(sys_i.segments, ref_i.segments))
        pairs.append(
            (
                ref_i.activity_id,
                sys_i.activity_id,
                inter,
                duration(union([sys_i.segments, ref_i.segments])),
                extra,
                miss,
            )
        )
    return pairs, n_mide_by_pair, rejected


def _metrics(protocol, points: list[DetPoint], n_mide_by_pair: dict, rejected: int) -> dict:
    """The activity's metrics read off its DET curve: Pmiss and weighted Pmiss at each target
    false-alarm rate (Rfa and Tfa), n-MIDE, and the area under the curve to each limit."""
    metrics: dict[str, float | int | None] = {}
    rfa_x = [p.rfa for p in points]
    tfa_points = [p for p in points if p.tfa is not None]
    tfa_x = [p.tfa for p in tfa_points if p.tfa is not None]
    for target in protocol.targets:
        metrics[f"p_miss@{target}rfa"] = _lookup(rfa_x, [p.p_miss for p in points], target)
        metrics[f"p_miss@{target}tfa"] = _lookup(tfa_x, [p.p_miss for p in tfa_points], target)
        metrics[f"w_p_miss@{target}rfa"] = _lookup(rfa_x, [p.w_p_miss for p in points], target)
        metrics[f"w_p_miss@{target}tfa"] = _lookup(tfa_x, [p.w_p_miss for p in tfa_points], target)
        metrics[f"n-mide@{target}rfa"] = _n_mide_at(points, target, n_mide_by_pair)
    values = [v for _, v in n_mide_by_pair.values()]
    metrics["n-mide"] = float(np.mean(values)) if values else None
    metrics["n-mide_num_rejected"] = rejected
    for limit in AUDC_LIMITS:
        for kind, xs, ys in (
            ("rfa", rfa_x, [p.p_miss for p in points]),
            ("tfa", tfa_x, [p.p_miss for p in tfa_points]),
        ):
            area = _audc(xs, ys, limit)
            metrics[f"AUDC@{limit}{kind}"] = area
            metrics[f"nAUDC@{limit}{kind}"] = area / limit
    return metrics


def _n_mide_at(points: list[DetPoint], target: float, by_pair: dict) -> float | None:
    eligible = [p for p in points if p.rfa <= target + EXACT]
    if not eligible:
        return None
    threshold = eligible[-1].threshold
    values = [v for conf, v in by_pair.values() if conf >= threshold]
    return float(np.mean(values)) if values else None


def _align(protocol, refs, systems, fps, congruence):
    """Kuhn-Munkres on (sys x ref), as the scorer: allowed pairs cost maxSim + 1 - sim."""
    if not refs or not systems:
        return [], list(systems), list(refs)
    allowed = np.array([[_allowed(protocol, s.segments, r.segments, fps) for r in refs] for s in systems])
    sims = np.array([1 + congruence(s.presence) for s in systems])[:, None] * np.ones(len(refs))
    if not allowed.any():
        return [], list(systems), list(refs)
    max_sim = sims[allowed].max()
    cost = np.where(allowed, max_sim + 1 - sims, max_sim + 1)
    rows, cols = linear_sum_assignment(cost)
    pairs = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if allowed[r, c]]
    matched = [(systems[r], refs[c]) for r, c in pairs]
    used_sys = {r for r, _ in pairs}
    used_ref = {c for _, c in pairs}
    return (
        matched,
        [s for i, s in enumerate(systems) if i not in used_sys],
        [r for j, r in enumerate(refs) if j not in used_ref],
    )


def _aggregate(results: dict[str, ActivityResult]) -> dict[str, float | int | None]:
    out: dict[str, float | int | None] = {}
    if not results:
        return out
    names = list(next(iter(results.values())).metrics)
    for metric in names:
        values = [v for r in results.values() if (v := r.metrics[metric]) is not None]
        out[f"mean-{metric}"] = float(np.mean(values)) if values else None
    pooled = [v for r in results.values() for v in r.n_mide_values]
    out["n-mide"] = float(np.mean(pooled)) if pooled else None
    out["n-mide_num_rejected"] = sum(r.n_mide_rejected for r in results.values())
    return out
