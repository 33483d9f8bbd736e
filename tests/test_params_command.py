"""``kneeocp params`` and the parameter roles it reads from the models' own equations."""

from __future__ import annotations

import pytest

from dynamics import MODELS, KneeParameters, get_model
from dynamics.base import parameter_roles
from problems.cli import main


@pytest.mark.parametrize(
    "name, ignored",
    [
        # the thesis' simplifications, found in the expressions: no parallel damping or muscle mass in the reduced
        # model (5.22), no tendon curve, mass or modulation in the minimal one (6.12, rigid tendon), c only in the
        # reduced model's branch switch
        ("reduced", {"Bm", "Mm"}),
        ("minimal", {"Mm", "c", "rho"}),
        ("complete", {"c", "lts"}),  # its tendon is a force state: only the stiffness Kt(Ft) enters (3.1–3.2)
        ("simplified_complete", {"c"}),
    ],
)
def test_unused_parameters_are_found_in_the_equations(name, ignored):
    roles = parameter_roles(MODELS[name])
    thesis = {k: v for k, v in roles.items() if not k.endswith("_h")}
    assert {k for k, v in thesis.items() if v == "unused"} == ignored
    assert all(roles[k] == "unused" for k in roles if k.endswith("_h"))  # no hamstrings without the antagonist


def test_the_antagonist_uses_the_hamstrings_parameters():
    roles = parameter_roles(get_model("minimal", antagonist=True))
    assert roles["Fmax_h"] == roles["r_h"] == roles["l0_h"] == "dynamics"
    assert roles["Mm_h"] == "unused"  # the minimal model's rigid tendon: no muscle mass, for either muscle


def test_params_lists_every_parameter_with_its_role(capsys):
    assert main(["params", "--model", "reduced"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{len(KneeParameters.names())} parameters; the reduced (4 states) model ignores")
    rows = {line.split()[0]: line for line in out[2:]}
    assert set(rows) == set(KneeParameters.names())
    assert rows["Bm"].rstrip().endswith("NO (no effect)") and "N*s/m" in rows["Bm"]
    assert rows["Fmax"].rstrip().endswith("yes") and "Table 2.1" in rows["Fmax"]


def test_a_bare_kneeocp_prints_its_commands(capsys):
    assert main([]) == 2  # a usage error, but one that teaches: every command with its one-line help
    err = capsys.readouterr().err
    assert err.startswith("usage: kneeocp") and all(c in err for c in ("simulate", "solve", "params", "sweep"))


def test_a_set_the_model_ignores_is_warned_and_recorded(tmp_path, capsys):
    # issue 15 item 4: --set Bm=0 on the reduced model (no parallel damping) used to give the default result silently
    out = tmp_path / "r.json"
    assert main(["solve", "min-time", "--model", "reduced", "--set", "Bm=0", "--nodes", "30", "--quiet",
                 "--json", str(out)]) in (0, 1)  # fmt: skip
    err = capsys.readouterr().err
    assert "warning: --set Bm has no effect on the reduced model" in err
    import json

    assert json.loads(out.read_text())["ignored_parameters"] == ["Bm"]
    assert main(["simulate", "--model", "minimal", "--set", "Mm=100", "--t-final", "0.1"]) == 0
    assert "--set Mm has no effect on the minimal model" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, shown",
    [
        (["solve", "min-time", "--help"], ["(default: lgr)", "(default: limited-memory)", "(default: 3000)"]),
        (["sweep", "--help"], ["local worker processes (default: 2)", "(default: out/sweep)"]),
        (["compare", "--help"], ["(default: out/compare)"]),
    ],
)
def test_help_shows_every_default(argv, shown, capsys):
    assert main(argv) == 0
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert all(s in out for s in shown), [s for s in shown if s not in out]
