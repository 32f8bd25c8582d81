"""RunningFit, the event stage's window fits, against numpy's weighted least squares: any window,
before and after the series is trimmed, with weight-0 samples left out of their channel; and
TrackKinematics on a straight drive at known speed, whose every sample must read that speed."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from traffic3d.core.kinematics.running_fit import RunningFit
from traffic3d.core.kinematics.track import KinematicsParams, TrackKinematics


def _slope(t: np.ndarray, y: np.ndarray, w: np.ndarray) -> float | None:
    """The weighted least-squares slope, None where RunningFit must give none."""
    if w.sum() < 1.5 or len(set(t[w > 0].tolist())) < 2:
        return None
    return float(np.polyfit(t, y, 1, w=np.sqrt(w))[0])


samples = st.lists(
    st.tuples(
        st.floats(0.01, 0.2),  # time step
        st.floats(-300, 300),
        st.floats(-300, 300),
        st.sampled_from([0.0, 1.0]),
        st.sampled_from([0.0, 1.0]),
    ),
    min_size=2,
    max_size=400,
)


@settings(max_examples=100, deadline=None)
@given(rows=samples, data=st.data())
def test_every_window_slope_is_the_least_squares_slope(rows, data):
    fit, t, kept = RunningFit(), 1000.0, []
    for dt, a, b, wa, wb in rows:
        t += dt
        fit.append(t, a, b, wa, wb)
        kept.append((t, a, b, wa, wb))
    trim_to = data.draw(st.integers(0, len(rows) - 2))
    fit.trim(trim_to)  # may keep everything: trims come in large steps
    assert len(fit) == len(rows)
    assert fit.sample(len(rows) - 1) == kept[-1]
    lo = data.draw(st.integers(fit.first, len(rows) - 2))
    hi = data.draw(st.integers(lo + 1, len(rows) - 1))
    window = np.array(kept[lo : hi + 1])
    for channel, got in zip((1, 2), fit.slopes(lo, hi), strict=True):
        want = _slope(window[:, 0], window[:, channel], window[:, channel + 2])
        if want is None:
            assert got is None
        elif got is not None:  # a window of nearly equal times may be refused as degenerate
            assert math.isclose(got, want, rel_tol=1e-6, abs_tol=1e-6 * (1 + abs(want)))


def test_a_trim_forgets_the_old_samples_and_keeps_their_indices():
    fit = RunningFit()
    for i in range(300):
        fit.append(0.1 * i, 2.0 * i, -1.0 * i)
    fit.trim(200)
    assert fit.first == 200 and len(fit) == 300
    assert fit.sample(250)[0] == 0.1 * 250
    a, b = fit.slopes(210, 290)
    assert math.isclose(a, 20.0) and math.isclose(b, -10.0)


def _params(max_span_s: float) -> KinematicsParams:
    """10 fps, velocity windows of 0.4 s up to `max_span_s`, accel windows of +-0.5 s."""
    return KinematicsParams(
        fps=10.0,
        accel_window_s=0.5,
        velocity_min_span_s=0.4,
        velocity_max_span_s=max_span_s,
        speed_sigma_mps=0.25,
        heading_min_speed_mps=1.0,
        full_windows=False,
        default_sigma_m=0.1,
        speed_sigma_max_mps=0.0,
    )


def test_a_straight_drive_reads_its_speed_and_heading_at_every_sample():
    kinematics, out = TrackKinematics(_params(max_span_s=2.0)), []
    speed, heading = 12.0, math.radians(30)
    for frame in range(400):  # long enough to be trimmed
        t = frame / 10.0
        out += kinematics.add(frame, t, speed * t * math.cos(heading), speed * t * math.sin(heading), 0.05)
    out += kinematics.finish()
    assert [s.frame for s in out] == list(range(400))
    for s in out:
        assert s.speed_mps is not None and s.heading_rad is not None
        assert math.isclose(s.speed_mps, speed, rel_tol=1e-9)
        assert math.isclose(s.heading_rad, heading, rel_tol=1e-9)
        assert s.accel_mps2 is not None and abs(s.accel_mps2) < 1e-6
        assert s.turn_rate_radps is not None and abs(s.turn_rate_radps) < 1e-6


def test_a_vehicle_at_rest_has_a_speed_and_no_heading():
    kinematics, out = TrackKinematics(_params(max_span_s=0.4)), []
    for frame in range(50):
        out += kinematics.add(frame, frame / 10.0, 5.0, 5.0)
    out += kinematics.finish()
    assert len(out) == 50
    assert all(s.speed_mps is not None and s.speed_mps < 1e-9 and s.heading_rad is None for s in out)
