"""Trajectories: the library's geometry and speeds, the cubic spline, CSV files good and bad."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualmm.core.angles import wrap_angle
from dualmm.errors import DualmmError, InvalidArrayError, InvalidParameterError, TrajectoryFileError
from dualmm.trajectories import (
    CSV_COLUMNS,
    LIBRARY,
    SampledTrajectory,
    circle,
    from_csv,
    lemniscate,
    library_trajectory,
    line,
    load_trajectory,
    paper,
    to_csv,
)

# A formation like the youBot's home: the object along −x, so φ = π sits on the wrap point.
H0 = np.array([0.1, 0.35, 0.3, 0.3, 0.05, math.pi])


def speeds(trajectory, times):
    """|dc/dt| [m/s] of the point of interest by central differences."""
    dt = 1e-6
    return np.linalg.norm(
        trajectory.sample(times + dt)[:, :3] - trajectory.sample(times - dt)[:, :3], axis=1
    ) / (2 * dt)


@pytest.mark.parametrize("name", ["circle", "lemniscate", "line"])
def test_library_trajectory_starts_at_h0_and_holds_the_shape(name):
    trajectory = library_trajectory(name, H0)
    times = np.linspace(0.0, trajectory.duration, 401)
    samples = trajectory.sample(times)
    np.testing.assert_allclose(samples[0, :5], H0[:5], atol=1e-15)
    np.testing.assert_allclose(abs(samples[0, 5]), math.pi, atol=1e-15)  # wrapped to (−π, π]
    np.testing.assert_allclose(samples[:, 3:5], np.tile(H0[3:5], (len(times), 1)), atol=1e-15)
    assert np.all(np.abs(np.abs(samples[:, 5]) - math.pi) < 1e-12)
    assert np.all((samples[:, 4:] > -math.pi) & (samples[:, 4:] <= math.pi))


def test_circle_has_its_radius_and_speed():
    trajectory = circle(H0, radius=0.25, period=10.0)
    times = np.linspace(0.0, 10.0, 201)
    centre = H0[:2] - [0.25, 0.0]
    xy = trajectory.sample(times)[:, :2]
    np.testing.assert_allclose(np.linalg.norm(xy - centre, axis=1), 0.25, atol=1e-12)
    np.testing.assert_allclose(speeds(trajectory, times), 2 * math.pi * 0.25 / 10.0, rtol=1e-6)
    np.testing.assert_allclose(trajectory.sample(10.0)[:3], H0[:3], atol=1e-12)  # one lap
    assert trajectory.parameters["speed"] == pytest.approx(2 * math.pi * 0.25 / 10.0)


def test_lemniscate_crosses_its_start_twice_at_its_peak_speed():
    trajectory = lemniscate(H0, size=0.3, period=20.0)
    np.testing.assert_allclose(trajectory.sample(10.0)[:3], H0[:3], atol=1e-12)
    peak = math.sqrt(2) * 0.3 * 2 * math.pi / 20.0
    times = np.linspace(0.0, 20.0, 2001)
    np.testing.assert_allclose(speeds(trajectory, times).max(), peak, rtol=1e-6)
    np.testing.assert_allclose(speeds(trajectory, np.array([0.0]))[0], peak, rtol=1e-6)


def test_line_moves_at_constant_speed_then_holds_its_end():
    trajectory = line(H0, displacement=(0.6, -0.8, 0.0), speed=0.5)  # ‖Δ‖ = 1 m: 2 s
    np.testing.assert_allclose(speeds(trajectory, np.linspace(0.01, 1.99, 50)), 0.5, rtol=1e-6)
    np.testing.assert_allclose(
        trajectory.sample([2.0, 3.0, 100.0])[:, :3], np.tile(H0[:3] + [0.6, -0.8, 0], (3, 1))
    )
    assert trajectory.duration == pytest.approx(4.0)


def test_paper_scenario_starts_offset_ends_at_rest_and_stays_within_the_platform_speed():
    trajectory = paper(H0)
    start = trajectory.sample(0.0)
    offset = np.array(trajectory.parameters["start_offset"])
    np.testing.assert_allclose(start[:5], (H0 + offset)[:5], atol=1e-15)
    end = trajectory.sample(trajectory.duration)
    np.testing.assert_allclose(end[:3], start[:3] + [trajectory.parameters["length"], 0.0, 0.0], atol=1e-12)
    times = np.linspace(0.0, trajectory.duration, 3001)
    speed = speeds(trajectory, times)
    assert speed[0] < 1e-6 and speed[-1] < 1e-6  # minimum-jerk: at rest at both ends
    assert 0.05 < speed.max() < 0.4  # moves, within the youBot platform's 0.4 m/s
    samples = trajectory.sample(times)
    np.testing.assert_allclose(samples[:, 3:5], np.tile(start[3:5], (len(times), 1)), atol=1e-15)
    np.testing.assert_allclose(paper(H0, start_offset=np.zeros(6)).sample(0.0), H0, atol=1e-15)


def test_sample_returns_one_row_for_a_scalar_and_k_rows_for_a_vector():
    trajectory = circle(H0)
    assert trajectory.sample(1.0).shape == (6,)
    assert trajectory.sample([0.0, 1.0, 2.0]).shape == (3, 6)
    np.testing.assert_array_equal(trajectory.sample([1.0])[0], trajectory.sample(1.0))
    with pytest.raises(InvalidArrayError):
        trajectory.sample([[0.0, 1.0]])
    with pytest.raises(InvalidArrayError):
        trajectory.sample(math.nan)


@pytest.mark.parametrize(
    ("factory", "kwargs"),
    [
        (circle, {"radius": 0.0}),
        (circle, {"period": -1.0}),
        (lemniscate, {"size": math.inf}),
        (line, {"speed": 0.0}),
        (line, {"displacement": (0.0, 0.0, 0.0)}),
        (paper, {"duration": 0.0}),
        (paper, {"start_offset": (0, 0, 0, -0.3, 0, 0)}),
    ],
)
def test_library_rejects_bad_parameters(factory, kwargs):
    with pytest.raises(InvalidParameterError):
        factory(H0, **kwargs)


def test_library_rejects_a_bad_start_formation():
    with pytest.raises(InvalidArrayError):
        circle([0.0, 0.0, 0.3, 0.3, 0.0])
    with pytest.raises(InvalidArrayError):
        circle([0.0, 0.0, math.nan, 0.3, 0.0, 0.0])
    with pytest.raises(InvalidParameterError):
        circle([0.0, 0.0, 0.3, 0.0, 0.0, 0.0])  # d = 0


def test_library_lookup_names_every_trajectory_and_lists_them_on_a_typo():
    assert set(LIBRARY) == {"paper", "circle", "lemniscate", "line", "doorway"}
    with pytest.raises(InvalidParameterError, match="paper, circle, lemniscate, line, doorway"):
        library_trajectory("cirlce", H0)


def test_doorway_moves_along_y_and_turns_the_azimuth_before_the_door():
    trajectory = library_trajectory("doorway", H0)
    t = np.array([0.0, 10.0, 15.0, 30.0, 40.0])
    h = trajectory.sample(t)
    np.testing.assert_allclose(h[0], H0, atol=1e-15)  # starts without error
    s = 10 * (t / 30) ** 3 - 15 * (t / 30) ** 4 + 6 * (t / 30) ** 5  # minimum jerk, held after 30 s
    s[-1] = 1.0
    np.testing.assert_allclose(h[:, 1], H0[1] + 1.6 * s, atol=1e-12)
    np.testing.assert_allclose(h[:, [0, 2, 3, 4]], np.tile(H0[[0, 2, 3, 4]], (5, 1)), atol=1e-15)
    assert s[2] > 1 / 3  # turned by mid-way (the door), held from then on
    turned = wrap_angle(h[:, 5] - H0[5])  # the trajectory gives angles in (−π, π]
    np.testing.assert_allclose(turned[2:], 0.5 * math.pi, atol=1e-12)
    assert 0.0 < turned[1] < 0.5 * math.pi


def test_spline_passes_through_its_samples_and_equals_scipys_natural_spline():
    scipy_interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.1, 1.0, 25))
    samples = rng.normal(size=(25, 6)) * 0.1
    samples[:, 3] += 0.5
    trajectory = SampledTrajectory(times, samples)
    np.testing.assert_allclose(trajectory.sample(times), samples, atol=1e-14)
    queries = np.linspace(times[0], times[-1], 777)
    reference = scipy_interpolate.CubicSpline(times, samples, bc_type="natural")(queries)
    np.testing.assert_allclose(trajectory.sample(queries), reference, atol=1e-12)


def test_spline_of_two_samples_is_the_straight_line_and_holds_outside():
    trajectory = SampledTrajectory([1.0, 3.0], [H0, H0 + [0.2, 0, 0, 0, 0, 0]])
    np.testing.assert_allclose(trajectory.sample(2.0)[0], H0[0] + 0.1, atol=1e-15)
    np.testing.assert_allclose(trajectory.sample([0.0, 1.0])[:, 0], H0[0], atol=1e-15)
    np.testing.assert_allclose(trajectory.sample(50.0)[0], H0[0] + 0.2, atol=1e-15)
    assert trajectory.duration == 3.0


def test_spline_joins_angles_the_short_way_across_pi():
    samples = np.tile(H0, (3, 1))
    samples[:, 5] = [3.0, -3.1, -2.9]  # φ passes through ±π between the first two samples
    trajectory = SampledTrajectory([0.0, 1.0, 2.0], samples)
    phi = trajectory.sample(np.linspace(0.0, 2.0, 201))[:, 5]
    distance_from_pi = np.abs(np.abs(phi) - math.pi)
    assert distance_from_pi.max() < 0.3  # never swings through 0
    np.testing.assert_allclose(trajectory.sample(1.0)[5], -3.1, atol=1e-15)


def test_csv_round_trip_is_exact(tmp_path):
    trajectory = paper(H0, duration=4.0)
    path = to_csv(trajectory, tmp_path / "paper.csv", times=np.linspace(0.0, 4.0, 41))
    assert path.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    loaded = from_csv(path)
    np.testing.assert_array_equal(loaded.times, np.linspace(0.0, 4.0, 41))
    np.testing.assert_array_equal(loaded.samples, trajectory.sample(np.linspace(0.0, 4.0, 41)))
    again = from_csv(to_csv(loaded, tmp_path / "again.csv"))
    np.testing.assert_array_equal(again.samples, loaded.samples)
    assert loaded.name == "paper" and loaded.duration == 4.0
    # between the samples, the spline follows the smooth original closely
    queries = np.linspace(0.0, 4.0, 333)
    np.testing.assert_allclose(loaded.sample(queries), trajectory.sample(queries), atol=2e-4)


def test_csv_reads_any_column_order_comments_and_blank_lines(tmp_path):
    path = tmp_path / "shuffled.csv"
    path.write_text(
        "# a comment\nphi,theta,d,z,y,x,t\n\n0.1,0.2,0.3,0.4,0.5,0.6,0\n0.1,0.2,0.3,0.4,0.5,0.7,1.5\n"
    )
    trajectory = from_csv(path)
    np.testing.assert_allclose(trajectory.sample(0.0), [0.6, 0.5, 0.4, 0.3, 0.2, 0.1])
    np.testing.assert_allclose(trajectory.sample(1.5)[0], 0.7)


def test_load_trajectory_takes_a_name_or_a_csv_file(tmp_path):
    path = to_csv(line(H0), tmp_path / "l.csv")
    assert load_trajectory(str(path), H0).name == "l"
    assert load_trajectory("lemniscate", H0).name == "lemniscate"
    with pytest.raises(TrajectoryFileError):
        load_trajectory(str(tmp_path / "missing.csv"), H0)


HEADER = "t,x,y,z,d,theta,phi\n"
ROW0 = "0,0,0,0.3,0.3,0,0\n"


@pytest.mark.parametrize(
    ("text", "line_number", "problem"),
    [
        ("t,x,y,z,d,theta\n0,0,0,0,0.3,0\n1,0,0,0,0.3,0\n", 1, "missing column 'phi'"),
        ("t,x,y,z,d,theta,phi,extra\n" + "0,0,0,0.3,0.3,0,0,1\n" * 2, 1, "unknown column 'extra'"),
        ("t,x,y,z,d,theta,phi,x\n" + "0,0,0,0.3,0.3,0,0,1\n" * 2, 1, "repeated column 'x'"),
        (HEADER + ROW0 + "1,0,abc,0.3,0.3,0,0\n", 3, "column 'y' is not a number: 'abc'"),
        (HEADER + ROW0 + "1,0,0,0.3,0.3,nan,0\n", 3, "column 'theta' is 'nan'"),
        (HEADER + ROW0 + "1,0,0,inf,0.3,0,0\n", 3, "column 'z' is 'inf'"),
        (HEADER + ROW0 + "0,0,0,0.3,0.3,0,0\n", 3, "t must be strictly increasing"),
        (HEADER + ROW0 + "2,0,0,0.3,0.3,0,0\n1,0,0,0.3,0.3,0,0\n", 4, "t must be strictly increasing"),
        (HEADER + ROW0 + "1,0,0,0.3,0.3,0\n", 3, "6 values; expected 7"),
        (HEADER + ROW0 + "1,0,0,0.3,0,0,0\n", 3, "d must be > 0"),
        (HEADER + "-2,0,0,0.3,0.3,0,0\n-1,0,0,0.3,0.3,0,0\n", 3, "the last t must be > 0"),
    ],
)
def test_bad_csv_file_names_the_file_the_line_and_the_problem(tmp_path, text, line_number, problem):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(TrajectoryFileError) as error:
        from_csv(path)
    message = str(error.value)
    assert str(path) in message
    assert f"line {line_number}:" in message
    assert problem in message
    assert isinstance(error.value, DualmmError)


@pytest.mark.parametrize(
    ("text", "problem"),
    [("", "empty file"), (HEADER, "0 data row(s)"), (HEADER + ROW0, "1 data row(s)")],
)
def test_csv_file_without_two_rows_is_refused(tmp_path, text, problem):
    path = tmp_path / "short.csv"
    path.write_text(text)
    with pytest.raises(TrajectoryFileError, match=problem.replace("(", r"\(").replace(")", r"\)")):
        from_csv(path)


def test_missing_or_unreadable_csv_file_is_refused(tmp_path):
    with pytest.raises(TrajectoryFileError, match="no such trajectory file"):
        from_csv(tmp_path / "nope.csv")
    with pytest.raises(TrajectoryFileError, match="cannot read"):
        from_csv(tmp_path)  # a folder
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00t,x")
    with pytest.raises(TrajectoryFileError, match="cannot read"):
        from_csv(binary)


def test_sampled_trajectory_rejects_bad_arrays():
    with pytest.raises(InvalidArrayError, match="at least 2"):
        SampledTrajectory([0.0], [H0])
    with pytest.raises(InvalidArrayError, match="strictly increasing"):
        SampledTrajectory([0.0, 1.0, 1.0], [H0, H0, H0])
    with pytest.raises(InvalidArrayError):
        SampledTrajectory([0.0, 1.0], [H0])
