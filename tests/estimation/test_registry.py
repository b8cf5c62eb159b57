"""The estimator registry is the one list: scenarios, the CLI and the engine read it."""

from __future__ import annotations

import pytest

from quadmanip.cli import main
from quadmanip.errors import InputError
from quadmanip.estimation.registry import ESTIMATOR_KINDS, ESTIMATORS, check_estimator
from quadmanip.sim import load_scenario
from quadmanip.sim.engine import Engine
from quadmanip.sim.scenario import ScenarioError, scenario_from_data


@pytest.mark.parametrize("kind", ESTIMATOR_KINDS, ids=lambda k: k.name)
def test_every_kind_flies(kind):
    sc = load_scenario("thesis").model_copy(update={"estimator": kind.name, "duration": 0.1})
    e = Engine(sc)
    assert (e.sensing is not None) == kind.uses_sensors
    assert e.advance() == 0


def test_scenario_refuses_an_unknown_estimator_naming_the_allowed():
    with pytest.raises((ScenarioError, InputError)) as exc:
        scenario_from_data({"name": "x", "estimator": "ekf"}, "test")
    msg = str(exc.value)
    assert "estimator" in msg and all(n in msg for n in ESTIMATORS)


def test_cli_choices_are_the_registry(capsys):
    assert main(["simulate", "--estimator", "ekf"]) == 2
    err = capsys.readouterr().err
    assert "--estimator 'ekf'" in err and ", ".join(ESTIMATORS) in err
    with pytest.raises(InputError):
        check_estimator("ekf")
