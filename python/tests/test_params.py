"""wheelbot.Params: every parameter of the variable table by its FMI name,
the paper's defaults, and the checks of `wheelbot simulate --set`."""

import math
import pickle

import pytest

import wheelbot
from conftest import cli_error


def test_names_are_the_tables_parameters_of_a_run():
    table = [v["name"] for v in wheelbot.variables() if v["in_params"]]
    assert list(wheelbot.Params.names()) == table
    for n in ["m_o", "m_p", "R", "l_p", "I_o", "g", "k_p", "tau_max", "K_t", "mu", "e_n",
              "v_bounce", "rtol", "h_max", "max_steps", "contact_model", "control_mode"]:
        assert n in table, n
    assert "reference" not in table and "hil_node" not in table


def test_defaults_are_the_papers_robot():
    p = wheelbot.Params()
    # The manual's model chapter: m_total 0.6 kg, m_p 0.125 kg, R 76 mm, l_p 51 mm, a thin
    # hoop, K_t = 60 / (2 pi 380).
    assert math.isclose(p.m_o + p.m_p, 0.600, rel_tol=1e-15)
    assert p.m_p == 0.125 and p.R == 0.076 and p.l_p == 0.051 and p.g == 9.81
    assert math.isclose(p.I_o, p.m_o * p.R**2, rel_tol=1e-15)
    assert math.isclose(p.K_t, 60 / (2 * math.pi * 380), rel_tol=1e-15)
    assert p.tau_max == 0.376 and p.k_p == 0.05
    assert p.contact_model == 1 and p.control_mode == 1
    assert isinstance(p.contact_model, int) and isinstance(p.mu, float)


def test_replace_to_dict_equality_repr_and_pickle():
    p = wheelbot.Params(mu=0.6, e_n=0.3)
    assert (p.mu, p.e_n) == (0.6, 0.3)
    assert repr(p) == "Params(mu=0.6, e_n=0.3)"
    assert eval(repr(p), {"Params": wheelbot.Params}) == p
    q = p.replace(mu=0.7)
    assert q.mu == 0.7 and p.mu == 0.6 and q != p
    assert q.replace(mu=0.6) == p and hash(q.replace(mu=0.6)) == hash(p)
    d = p.to_dict()
    assert list(d) == list(wheelbot.Params.names())
    assert wheelbot.Params(**d) == p
    assert pickle.loads(pickle.dumps(p)) == p
    assert repr(wheelbot.Params()) == "Params()"
    assert p != "Params(mu=0.6, e_n=0.3)"


@pytest.mark.parametrize(
    "name, value",
    [("mu", "12"), ("rtol", "1.0"), ("g", "1e50"), ("m_o", "0"), ("contact_model", "5"),
     ("control_mode", "3"), ("max_steps", "0"), ("observer_bw", "1e-300")],
)
def test_refusals_are_the_clis(name, value):
    # The same check and the same words as --set (the CLI's message is
    # "--set NAME: ..."; Params's "parameter `NAME`: ...").
    cli = cli_error("--set", f"{name}={value}")
    x = int(value) if name in ("contact_model", "control_mode", "max_steps") else float(value)
    with pytest.raises(wheelbot.ParameterError) as e:
        wheelbot.Params(**{name: x})
    msg = str(e.value)
    assert f"`{name}`" in msg
    tail = cli.split(f"--set {name}: ", 1)[1].replace(f"parameter `{name}` ", "")
    assert msg.endswith(tail), (msg, cli)


def test_relations_between_parameters_are_checked_as_by_the_cli():
    cli = cli_error("--set", "l_p=0.2")
    with pytest.raises(wheelbot.ParameterError) as e:
        wheelbot.Params(l_p=0.2)
    assert str(e.value) in cli
    # And a valid pair is taken.
    assert wheelbot.Params(R=0.3, l_p=0.2).l_p == 0.2
