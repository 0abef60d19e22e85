"""Actuator loads along a path (`cad2sim torques`, :mod:`cad2sim.loads`) and the path reader:
the differentiation against a path known in closed form, the limits said, every bad input
refused with its file, column or line, and nothing written then."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import cad2sim
from cad2sim.cli import app
from cad2sim.io.path_csv import read_path
from cad2sim.loads import actuator_loads
from conftest import EXAMPLES

runner = CliRunner()
PALLETIZER_PATH = EXAMPLES / "palletizer" / "pick_place.csv"


def run(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def closed_form(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A planar_2r path in rad and its exact rates and accelerations."""
    w = np.array([1.3, 2.1])
    a = np.array([0.8, 0.5])
    q = a * np.sin(w * t[:, None])
    return q, a * w * np.cos(w * t[:, None]), -a * w**2 * np.sin(w * t[:, None])


def write_path(file, t, q, header="t [s],q_1_2 [rad],q_2_3 [rad]"):
    rows = [",".join(f"{x:.15g}" for x in (ti, *qi)) for ti, qi in zip(t, q, strict=True)]
    file.write_text(header + "\n" + "\n".join(rows) + "\n")


def test_the_torques_of_a_sampled_path_match_the_exact_states(tmp_path):
    """The stated scheme (second-order central differences) on a 500 Hz path: the forces equal
    inverse dynamics at the exact q̇, q̈ to the scheme's order, gravity sideways so it acts."""
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    t = np.linspace(0, 2, 1001)
    q, qd, qdd = closed_form(t)
    file = tmp_path / "path.csv"
    write_path(file, t, q)
    g = np.array([0.0, -9.81, 0.0])
    loads = actuator_loads(mech, read_path(file, mech.model), g=g)
    exact = mech.inverse_dynamics(q, qd, qdd, g)
    inner = slice(1, -1)  # the ends are one-sided
    np.testing.assert_allclose(loads.qd[inner], qd[inner], atol=2e-5)
    np.testing.assert_allclose(loads.tau[inner], exact[inner], atol=1e-4 * np.abs(exact).max())
    # given rates and accelerations are used as given
    with_rates = tmp_path / "rates.csv"
    header = "t,q_1_2 [rad],q_2_3 [rad],q_1_2_dot [rad/s],q_2_3_dot [rad/s],"
    header += "q_1_2_ddot [rad/s^2],q_2_3_ddot [rad/s^2]"
    write_path(with_rates, t[:5], np.hstack([q, qd, qdd])[:5], header)
    given = actuator_loads(mech, read_path(with_rates, mech.model), g=g)
    np.testing.assert_allclose(given.tau, exact[:5], rtol=1e-12, atol=1e-12)
    assert given.derived == "given in the path"


def test_torques_of_the_palletizer_cycle_are_the_parallelograms_input_forces(tmp_path):
    mech = cad2sim.load(EXAMPLES / "palletizer")
    result = run(
        "torques",
        EXAMPLES / "palletizer",
        "--path",
        PALLETIZER_PATH,
        "--payload",
        "100@F_7_tool",
        "-o",
        tmp_path / "loads",
    )
    assert result.exit_code == 0, result.output
    assert "actuator loads of palletizer over 6.6 s (661 samples)" in result.output
    assert "payload 100 kg at F_7_tool" in result.output
    assert "every actuator stays within its effort, velocity and position limits" in result.output
    rows = {
        line.split()[0]: line.split()
        for line in result.output.splitlines()
        if line.startswith("q_")
    }
    assert set(rows) == {"q_1_2", "q_2_3", "q_3_4", "q_5_7"}  # the inputs, not the rod's joints
    table = np.loadtxt(tmp_path / "loads" / "loads.csv", delimiter=",", comments="#", skiprows=3)
    header = (tmp_path / "loads" / "loads.csv").read_text().splitlines()[2].split(",")
    assert header[-4:] == ["tau_1_2 [N*m]", "tau_2_3 [N*m]", "tau_3_4 [N*m]", "tau_5_7 [N*m]"]
    degrees = np.pi / 180
    q = table[:, [1, 4, 7, 10]] * degrees
    qd = table[:, [2, 5, 8, 11]] * degrees
    qdd = table[:, [3, 6, 9, 12]] * degrees
    tau = mech.inverse_dynamics(q, qd, qdd, payload=(100.0, "F_7_tool"))
    np.testing.assert_allclose(table[:, -4:], tau, rtol=1e-7, atol=1e-6)
    # the peak printed is the CSV's
    peak = float(rows["q_3_4"][1])
    assert peak == pytest.approx(np.abs(tau[:, 2]).max(), rel=1e-3)
    assert (tmp_path / "loads" / "loads.png").stat().st_size > 20_000


def test_exceeded_limits_are_said_with_the_coordinate_and_numbers(tmp_path, example_copy):
    model = example_copy("planar_2r")
    model.replace("mechanism.yaml", "velocity: 240, effort: 12", "velocity: 20, effort: 0.001")
    t = np.linspace(0, 2, 201)
    q, _, _ = closed_form(t)
    write_path(tmp_path / "p.csv", t, q * 4)  # 3.2 rad: past q_1_2 160 deg
    result = run(
        "torques",
        model.folder,
        "--path",
        tmp_path / "p.csv",
        "--gravity",
        "0,-9.81,0",
        "-o",
        tmp_path / "out",
    )
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert "exceeds: q_2_3 needs" in text and "its effort limit is 0.001 N*m" in text
    assert "exceeds: q_2_3 moves at" in text and "its velocity limit is 20 deg/s" in text
    assert "exceeds: q_1_2 leaves its limits [-160, 160] deg at t =" in text


@pytest.mark.parametrize(
    ("text", "args", "message"),
    [
        ("q_1_2,q_2_3\n1,2\n3,4\n5,6\n", [], "no time column t: give its sample rate (--rate HZ)"),
        ("t,q_1_2,q_2_3\n0,1,2\n1,3,4\n2,5,6\n", ["--rate", "100"], "a rate is for paths without"),
        (
            "t,q_1_2,q_2_3\n0,1,2\n1,3,4\n1,5,6\n",
            [],
            "must increase from row to row; it does not at line 4",
        ),
        ("q_1_2,q_2_3\n1,2\n", ["--rate", "10"], "a path of 1 sample(s) cannot be differentiated"),
        (
            "t,q_1_2 [mm],q_2_3,q_9_9,q_1_2_dot\n",
            [],
            "column q_1_2 [mm]: a angle in rad, deg; found mm",
        ),
        ("t,q_1_2,q_2_3\n0,1,x\n", [], "lines 2 are not"),
        (
            "q_1_2,q_2_3\n1,2\n3,4\n5,6\n",
            ["--rate", "10", "--payload", "2.5"],
            "--payload must be KG@FRAME",
        ),
        (
            "q_1_2,q_2_3\n1,2\n3,4\n5,6\n",
            ["--rate", "10", "--payload", "2@F_9"],
            "payload frame 'F_9'",
        ),
        (
            "q_1_2,q_2_3\n1,2\n3,4\n5,6\n",
            ["--rate", "10", "--gravity", "0,0"],
            "--gravity must be three",
        ),
    ],
)
def test_bad_paths_and_options_are_refused_with_where_and_nothing_is_written(
    tmp_path, text, args, message
):
    file = tmp_path / "p.csv"
    file.write_text(text)
    result = run("torques", EXAMPLES / "planar_2r", "--path", file, *args, "-o", tmp_path / "out")
    assert result.exit_code == 1, result.output
    assert message in " ".join(result.output.split()), result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


def test_a_header_says_every_problem_at_once(tmp_path):
    file = tmp_path / "p.csv"
    file.write_text("t [h],q_1_2,q_1_2,q_9_9,q_1_2_dot\n")
    with pytest.raises(cad2sim.InputError) as caught:
        read_path(file, cad2sim.load(EXAMPLES / "planar_2r").model)
    text = str(caught.value)
    assert text.startswith(str(file))
    for part in (
        "column t [h]: time in s, ms; found h",
        "column q_1_2 is given twice",
        "column q_9_9 is neither a coordinate",
        "lacks the coordinates of q_2_3",
        "lacks the rates of q_2_3 (give all 2 or none)",
    ):
        assert part in text


def test_units_in_the_header_are_converted_once(tmp_path):
    """mm and deg model, the same path in its units and in SI read equal."""
    mech = cad2sim.load(EXAMPLES / "scara")
    names = mech.coordinates
    quantities = [v.quantity for v in mech.model.coordinates]
    q = mech.sample(3, np.random.default_rng(0))
    factors = np.array([mech.model.units.factor(k) for k in quantities])

    def rows(values):
        return "\n".join(",".join(f"{x:.17g}" for x in row) for row in values)

    model_units, si = tmp_path / "a.csv", tmp_path / "b.csv"
    model_units.write_text(",".join(names) + "\n" + rows(q / factors))
    units = ["m" if k == "length" else "rad" for k in quantities]
    header = ",".join(f"{n} [{u}]" for n, u in zip(names, units, strict=True))
    si.write_text(header + "\n" + rows(q))
    np.testing.assert_allclose(read_path(model_units, mech.model).q, q, rtol=1e-14)
    np.testing.assert_allclose(read_path(si, mech.model).q, q, rtol=1e-14)
