"""wheelbot.simulate is `wheelbot simulate`: the same CSV cells and the same
summary, bit for bit, for both built-in references and both contact models
(and for a reference table, as an array and as the file)."""

import numpy as np
import pytest

import wheelbot
from conftest import run_cli


@pytest.mark.parametrize("reference", ["vertical-jump", "horizontal-jump"])
@pytest.mark.parametrize("contact_model", [0, 1])
def test_simulate_equals_the_cli(tmp_path, reference, contact_model):
    rows, summary = run_cli(
        tmp_path, "--reference", reference, "--set", f"contact_model={contact_model}"
    )
    res = wheelbot.simulate(wheelbot.Params(contact_model=contact_model), reference=reference)
    assert len(res) == len(rows)
    for name in wheelbot.OUTPUTS:
        cli = np.array([float(r[name]) for r in rows])
        # Bit for bit: the CLI's cells are shortest round-trip decimals.
        assert np.array_equal(res[name], cli), name
    assert list(res.event) == [r["event"] for r in rows]
    assert res.summary == summary
    if contact_model == 0:
        assert summary["terminated"] and res.t[-1] == summary["landing_time"]
    else:
        assert len(res.flights) > 1


def test_a_knots_table_equals_its_file_and_the_cli(tmp_path):
    knots = np.array([[0.0, 0.0], [4.0, -8.0], [5.0, -40.0], [5.0, 200.0], [8.0, 200.0]])
    f = tmp_path / "ref.csv"
    f.write_text("time,psi_dot_ref\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in knots))
    rows, summary = run_cli(tmp_path, "--reference-file", str(f), "--t-end", "6", "--dt", "2e-3")
    a = wheelbot.simulate(reference=knots, t_end=6, output_interval=2e-3)
    b = wheelbot.simulate(reference=f, t_end=6, output_interval=2e-3)
    for name in wheelbot.OUTPUTS:
        cli = np.array([float(r[name]) for r in rows])
        assert np.array_equal(a[name], cli) and np.array_equal(b[name], cli), name
    assert a.summary == summary == b.summary


def test_result_columns_and_pandas():
    res = wheelbot.simulate(reference="vertical-jump", t_end=6.0, output_interval=1e-2)
    assert res.names == list(wheelbot.OUTPUTS)
    assert res.t[0] == 0.0 and res.t[-1] == 6.0
    with pytest.raises(ValueError):
        res["y"][0] = 1.0  # read-only
    with pytest.raises(KeyError, match="no output 'z'"):
        res["z"]
    df = res.to_pandas()
    assert list(df.columns) == list(wheelbot.OUTPUTS) + ["event"]
    assert df["jumps"].dtype == np.int64
    assert (df["event"] == "liftoff").sum() == res.summary["jumps"] - sum(
        f["bounce"] for f in res.flights
    )
    # The summary's first flight is the flights' first.
    f0 = res.flights[0]
    assert res.summary["liftoff_time"] == f0["liftoff_time"]
    assert res.summary["apex_y"] == f0["apex_y"] == max(
        res["y"][(res.t >= f0["liftoff_time"]) & (res.t <= f0["landing_time"])]
    )
