"""WheelPendulum.fmu through fmpy: valid, equal to the CLI, independent of
the communication grid, and driven by inputs as by its own profile."""

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

REALS = [
    "x", "y", "phi", "theta", "psi", "x_dot", "y_dot", "phi_dot", "theta_dot", "psi_dot",
    "x_com", "y_com", "tau", "I_q", "lambda_1", "lambda_2", "energy", "motor_work", "psi_dot_target",
]


def vertical_jump_ref(t):
    """The paper's vertical-jump reference (docs/src/model.md), rad/s."""
    t = np.asarray(t, dtype=float)
    return np.where(t < 5.0, -2.0 * t, np.where(t < 5.2, -40.0, 200.0))


def test_fmpy_validation_reports_no_problem(fmu_path):
    assert validate_fmu(fmu_path) == []


def test_model_description_declares_the_interface(fmu_path):
    md = read_model_description(fmu_path)
    names = {v.name: v for v in md.modelVariables}
    for p in ["m_o", "m_p", "R", "l_p", "I_o", "g", "k_p", "tau_max", "K_t", "rtol", "reference", "control_mode"]:
        assert names[p].causality == "parameter", p
    for i in ["psi_dot_ref", "tau_cmd"]:
        assert names[i].causality == "input", i
    for o in REALS + ["phase", "jumps", "liftoff_time", "landing_time"]:
        assert names[o].causality == "output", o
    assert names["phase"].type == "Integer" and names["phase"].variability == "discrete"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


def test_vertical_jump_reproduces_the_cli_and_stops_at_the_landing(fmu_path, cli_vertical_jump):
    r = simulate_fmu(
        fmu_path, start_values={"reference": 1, "contact_model": 0}, output_interval=1e-3, output=REALS + ["phase"]
    )
    cli = {round(float(row["time"]), 12): row for row in cli_vertical_jump}
    landing = [float(row["time"]) for row in cli_vertical_jump if row["event"] == "landing"]
    assert len(landing) == 1
    # fmpy ends with a row at fmi2LastSuccessfulTime = the landing.
    assert abs(r["time"][-1] - landing[0]) < 1e-12
    assert r["time"][-2] < landing[0]
    compared = 0
    for row in r:
        c = cli.get(round(float(row["time"]), 12))
        assert c is not None, f"no CLI row at t = {row['time']}"
        for n in REALS:
            a, b = float(row[n]), float(c[n])
            assert abs(a - b) <= 1e-9 * max(1.0, abs(b)), (row["time"], n, a, b)
        compared += 1
    assert compared == len(r) > 5000
    assert abs(r["y"][-1]) < 1e-9  # on the ground at the end


def test_full_model_reproduces_the_cli_through_slips_impacts_and_flights(fmu_path, cli_vertical_jump_full):
    """The default contact model to the default stop time (8 s): fmpy's rows
    equal the CLI's, and the FMU counts the landings the CLI reports."""
    out = REALS + ["v_slip", "friction_loss", "impact_loss", "landings", "phase"]
    r = simulate_fmu(fmu_path, start_values={"reference": 1}, output_interval=1e-3, output=out)
    assert abs(r["time"][-1] - 8.0) < 1e-12, "runs to the stop time, not to the landing"
    cli = {round(float(row["time"]), 12): row for row in cli_vertical_jump_full}
    landings = [row for row in cli_vertical_jump_full if row["event"] == "landing"]
    assert len(landings) >= 2
    assert int(r["landings"][-1]) == len(landings)
    compared = 0
    for row in r:
        c = cli.get(round(float(row["time"]), 12))
        assert c is not None, f"no CLI row at t = {row['time']}"
        for n in REALS + ["v_slip", "friction_loss", "impact_loss"]:
            a, b = float(row[n]), float(c[n])
            assert abs(a - b) <= 1e-9 * max(1.0, abs(b)), (row["time"], n, a, b)
        compared += 1
    assert compared == len(r) > 7000
    assert set(int(p) for p in r["phase"]) == {0, 1, 2}, "rolls, slips and flies"


def liftoff_time(fmu_path, step):
    r = simulate_fmu(
        fmu_path, start_values={"reference": 1}, step_size=step, output_interval=step,
        output=["liftoff_time", "landing_time"],
    )
    return r["liftoff_time"][-1], r["landing_time"][-1]


def test_lift_off_is_independent_of_the_communication_step(fmu_path):
    runs = {h: liftoff_time(fmu_path, h) for h in [1e-4, 1e-3, 1.7e-3]}
    lift = [t for t, _ in runs.values()]
    land = [t for _, t in runs.values()]
    assert 5.0 < lift[0] < 5.4  # inside the last reference segment, as in the paper
    assert max(lift) - min(lift) < 1e-9, runs
    assert max(land) - min(land) < 1e-9, runs


def test_input_driven_run_follows_the_builtin_profile(fmu_path):
    """reference = 0 with psi_dot_ref from fmpy's input: the controller
    tracks exactly the value fmpy applies at each communication point (the
    FMU holds inputs over a step). The built-in profile at the same points
    is then the same staircase sampled from the continuous profile, so the
    two runs agree up to the zero-order-hold error of the -2t ramp."""
    h = 1e-3
    t_in = np.array([0.0, 5.0, 5.0, 5.2, 5.2, 6.0])
    u_in = np.array([0.0, -10.0, -40.0, -40.0, 200.0, 200.0])
    signals = np.array(
        [(t, u, 0.0) for t, u in zip(t_in, u_in)],
        dtype=[("time", float), ("psi_dot_ref", float), ("tau_cmd", float)],
    )
    out = ["psi_dot_target", "x", "liftoff_time", "landing_time"]
    # The paper's model: after its landing the full model's hops are
    # chaotic (docs/src/model.md), and a 1 ms staircase moves them.
    paper = {"contact_model": 0}
    a = simulate_fmu(
        fmu_path, start_values={"reference": 0, **paper}, input=signals, step_size=h, output_interval=h, output=out
    )
    b = simulate_fmu(fmu_path, start_values={"reference": 1, **paper}, step_size=h, output_interval=h, output=out)
    # The row at t_k reports the target held over the step that ended
    # there: the profile's value at t_(k-1), where fmpy applied it.
    t = a["time"]
    assert np.allclose(a["psi_dot_target"][1:-1], vertical_jump_ref(t[:-2]), rtol=0, atol=1e-12)
    # Both runs lift off and land; a staircase of 1 ms against the ramp
    # (at most 2 mrad/s of reference error) moves the events by far less
    # than one communication step.
    assert a["liftoff_time"][-1] > 0 and a["landing_time"][-1] > a["liftoff_time"][-1]
    assert abs(a["liftoff_time"][-1] - b["liftoff_time"][-1]) < h
    assert abs(a["landing_time"][-1] - b["landing_time"][-1]) < h
    n = min(len(a), len(b)) - 1
    assert np.max(np.abs(a["x"][:n] - b["x"][:n])) < 1e-3


def test_torque_mode_input_is_clamped_to_tau_max(fmu_path):
    signals = np.array([(0.0, 0.0, 5.0), (1.0, 0.0, 5.0)], dtype=[("time", float), ("psi_dot_ref", float), ("tau_cmd", float)])
    r = simulate_fmu(
        fmu_path, start_values={"control_mode": 0}, input=signals, stop_time=0.01,
        output_interval=1e-3, output=["tau", "I_q"],
    )
    md = read_model_description(fmu_path)
    tau_max = float(next(v.start for v in md.modelVariables if v.name == "tau_max"))
    K_t = float(next(v.start for v in md.modelVariables if v.name == "K_t"))
    assert np.allclose(r["tau"], tau_max)
    assert np.allclose(r["I_q"], tau_max / K_t)


def test_example_draws_the_paper_figure(fmu_path, tmp_path):
    import subprocess
    import sys

    from conftest import ROOT

    png = tmp_path / "vj.png"
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "fmpy_vertical_jump.py"), "--fmu", fmu_path, "--out", str(png)],
        check=True, capture_output=True, text=True,
    ).stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The jump follows the reference's step to 200 rad/s at t = 5.2 s.
    lift = float(out.split("lift-off ")[1].split(" s")[0])
    assert 5.2 < lift < 5.4, out


# The FMI 2.0 standard's function list for Co-Simulation FMUs (section 2.1
# common functions, 4.2 co-simulation functions).
FMI2_CS_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep",
    "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}


def test_shared_library_exports_the_34_functions_only_and_links_no_zenoh(unpacked):
    import subprocess

    _, so = unpacked
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], check=True, capture_output=True, text=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert len(FMI2_CS_FUNCTIONS) == 34
    assert exported == FMI2_CS_FUNCTIONS
    assert b"zenoh" not in so.read_bytes().lower()
