"""The stability map (dualmm/batch/stability_map.py, ``dualmm stability``): the boundary measured on the
linearised plant within one grid cell of the linear theory's for d = 0, 1, 2, and the command's files."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from dualmm.batch.stability_map import COLUMNS, measured_boundary, stability_table
from dualmm.cli import main
from dualmm.control.stability import minimum_stable_gain

CELL = 0.05


def test_the_boundary_measured_on_the_linear_plant_is_the_theorys_within_one_cell(robot):
    gains = np.round(np.arange(CELL, 1.0 - 1e-9, CELL), 10).tolist()
    table = stability_table(robot, gains, [0.05], [0, 1, 2], steps=600, plant="linear")
    assert set(table) == set(COLUMNS)
    for delay in (0, 1, 2):
        theory = max(minimum_stable_gain(delay), 0.0)  # d = 0, 1: every gain of (0, 1) is stable
        measured = measured_boundary(table, delay, 0.05)
        assert abs(measured - max(theory, gains[0])) <= CELL + 1e-12, (delay, measured, theory)
    assert np.mean(table["converged"] == table["theory_stable"]) >= 0.9
    unstable = table["delay"] == 2
    growth, radius = table["error_growth"][unstable], table["spectral_radius"][unstable]
    # growing where the theory says so; not at its rate: as the error grows, q moves far and the linear
    # plant's J(q(k)) departs from the delayed J(q(k − d)) the controller inverts
    assert np.all(growth[radius > 1.0] > 1.0)  # (a converged run ends at round-off: growth 1 there)


def test_the_command_writes_the_table_and_the_figure(tmp_path, capsys):
    out = tmp_path / "stability"
    code = main(
        ["stability", "--gains", "0.3,0.9", "--periods", "0.05", "--delays", "0,5", "--steps", "120",
         "--out", str(out)]
    )  # fmt: skip
    assert code == 0
    with open(out / "stability.csv") as file:
        rows = list(csv.DictReader(file))
    assert list(rows[0]) == list(COLUMNS) and len(rows) == 4
    by_cell = {(row["gain"], row["delay"]): row for row in rows}
    assert (
        by_cell[("0.9", "5")]["theory_stable"] == "true" and by_cell[("0.3", "5")]["theory_stable"] == "false"
    )
    assert by_cell[("0.3", "5")]["converged"] == "false" and by_cell[("0.9", "0")]["converged"] == "true"
    assert (out / "stability.png").stat().st_size > 10_000
    assert "4 cells" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [("--gains", "0.5,1.5", "--gains"), ("--delays", "-1", "--delays"), ("--periods", "x", "--periods")],
)
def test_bad_grids_exit_2_with_one_line(tmp_path, capsys, option, value, message):
    assert main(["stability", option, value, "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_the_commands_plain_data_copies_are_the_librarys():
    from dualmm.batch import stability_map
    from dualmm.cli import stability

    assert stability.PLANTS == stability_map.PLANTS


def test_the_noise_figure_puts_the_measured_steady_std_on_the_closed_form(tmp_path, capsys):
    """--noise: 400 seeded runs a noise std (1600 samples over the four position rows: the std's own
    sampling error ≈ 1/√3200 ≈ 1.8 %), d = 0, 2 at w = 0.6 (d = 5 is unstable there: left out); each
    point within 10 % of the closed form, and the figure written."""
    from dualmm.batch.noise_map import NOISE_COLUMNS
    from dualmm.control.stability import steady_error_std

    out = tmp_path / "noise"
    code = main(
        ["stability", "--gains", "0.9", "--periods", "0.05", "--delays", "0,2,5", "--steps", "120",
         "--noise", "1e-5,1e-4", "--noise-runs", "400", "--out", str(out), "--no-progress"]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    with open(out / "noise.csv") as file:
        rows = list(csv.DictReader(file))
    assert list(rows[0]) == list(NOISE_COLUMNS) and len(rows) == 4
    assert sorted({row["delay"] for row in rows}) == ["0", "2"]
    for row in rows:
        expected = steady_error_std(0.6, int(row["delay"]), float(row["noise"]))
        assert float(row["theory_std"]) == pytest.approx(expected, rel=1e-12)
        assert float(row["measured_std"]) == pytest.approx(expected, rel=0.10), row
    assert (out / "noise.png").stat().st_size > 10_000
    assert "noise: 4 points" in capsys.readouterr().out
