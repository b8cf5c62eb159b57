"""[sweep] tables: keys, order, and every bad key/range/distribution named before any run."""

from __future__ import annotations

import copy

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadmanip.cli import main
from quadmanip.sweep import SweepError
from quadmanip.sweep.spec import load_sweep, sweep_from_dict

BASE = {
    "name": "short", "duration": 12.0, "controller": "fbl",
    "target": [{"t_start": 0.0, "t_arrive": 4.0, "position": [0.5, 0.0, 1.0],
                "orientation": [0.0, 0.6, 0.0]},
               {"t_start": 6.0, "t_arrive": 10.0, "position": [1.0, 0.5, 1.5],
                "orientation": [0.2, 0.8, 0.3]}],
    "payload": [{"mass": 0.1, "pick": 5.0, "place": 11.0}],
}


def _spec(sweep, **kw):
    data = copy.deepcopy(BASE) | kw
    data["sweep"] = sweep
    return sweep_from_dict(data, "test.toml")


def test_grid_random_seeds_order_and_keys():
    spec = _spec({"n": 2, "seed": 3, "seeds": [4, 7],
                  "grid": {"payload.0.mass": [0.05, 0.2], "target.1.position": [[1, 1, 2]]},
                  "random": {"arm.b1": {"uniform": [0.0, 0.01]},
                             "rotors.2.K_F": {"normal": [1.5e-5, 1e-7]},
                             "controller": {"choice": ["fbl", "fmrlc"]}}},
                 estimator="dcm")
    runs = spec.runs()
    assert spec.n_runs == len(runs) == 2 * 1 * 2 * 2
    assert spec.keys == ["payload.0.mass", "target.1.position", "arm.b1", "rotors.2.K_F",
                         "controller", "sensors.seed"]
    # cells outermost, then samples, seeds fastest; samples shared by the cells
    assert [r.cell for r in runs] == [0, 0, 0, 0, 1, 1, 1, 1]
    assert [r.values["sensors.seed"] for r in runs] == [4, 7] * 4
    assert runs[0].values["arm.b1"] == runs[1].values["arm.b1"] == runs[4].values["arm.b1"]
    assert runs[0].values["arm.b1"] != runs[2].values["arm.b1"]
    r = runs[5]
    sc = r.scenario
    assert sc.payload[0].mass == 0.2 and sc.target[1].position == (1.0, 1.0, 2.0)
    assert sc.sensors.seed == 7 and sc.controller == r.values["controller"]
    assert sc.params.overrides == {"arm.b1": r.values["arm.b1"],
                                   "rotors.2.K_F": r.values["rotors.2.K_F"]}
    assert sc.system_params().rotors[1].K_F == r.values["rotors.2.K_F"]
    # deterministic
    again = _spec({"n": 2, "seed": 3, "seeds": [4, 7],
                   "grid": {"payload.0.mass": [0.05, 0.2], "target.1.position": [[1, 1, 2]]},
                   "random": {"arm.b1": {"uniform": [0.0, 0.01]},
                              "rotors.2.K_F": {"normal": [1.5e-5, 1e-7]},
                              "controller": {"choice": ["fbl", "fmrlc"]}}},
                  estimator="dcm").runs()
    assert [a.scenario == b.scenario for a, b in zip(runs, again, strict=True)] == [True] * 8


def test_vector_entries_gains_and_n_override():
    spec = _spec({"grid": {"initial.q.2": [0.0, 0.2], "gains.fmrlc.learning_gain": [0.05]}})
    runs = spec.runs(check=False)
    assert [r.scenario.initial.q[2] for r in runs] == [0.0, 0.2]
    assert runs[0].scenario.gains == {"fmrlc": {"learning_gain": 0.05}}
    spec = _spec({"n": 5, "random": {"payload.0.mass": {"uniform": [0.05, 0.25]}}})
    assert _spec(spec and {"n": 5, "random": {"payload.0.mass": {"uniform": [0.05, 0.25]}}}
                 ).n_runs == 5
    from quadmanip.sweep.spec import sweep_from_dict as f

    d = copy.deepcopy(BASE) | {"sweep": {"n": 5, "random": {"payload.0.mass":
                                                             {"uniform": [0.05, 0.25]}}}}
    assert f(d, "x", n=3).n_runs == 3


@pytest.mark.parametrize("sweep, extra, match", [
    ({"grid": {"payload.0.mas": [0.1]}}, {}, "unknown key 'mas'"),
    ({"grid": {"payload.0.mass": []}}, {}, "empty grid"),
    ({"n": 4, "random": {"payload.0.mass": {"uniform": [-0.1, 0.2]}}}, {}, "greater than 0"),
    ({"n": 0, "random": {"payload.0.mass": {"uniform": [0.05, 0.2]}}}, {}, "sweep.n = 0"),
    ({"random": {"payload.0.mass": {"uniform": [0.05, 0.2]}}}, {}, "sweep.n: missing"),
    ({"n": 2, "random": {"arm.b1": {"gauss": [0, 1]}}}, {}, "unknown distribution 'gauss'"),
    ({"n": 2, "random": {"arm.b1": {"normal": [0.0, 0.0]}}}, {}, "std must be > 0"),
    ({"n": 2, "random": {"arm.b1": {"uniform": [0.2, 0.1]}}}, {}, "low must be < high"),
    ({"n": 2, "random": {"arm.b1": {"choice": []}}}, {}, "non-empty list"),
    ({"grid": {"payload.1.mass": [0.1]}}, {}, "payload has 1 entries"),
    ({"grid": {"rotors.5.K_F": [1e-5]}}, {}, "not a rotor number"),
    ({"grid": {"arm.bogus": [1.0]}}, {}, "unknown key 'bogus'"),
    ({"grid": {"gains.not_a_gain": [1.0]}}, {}, "not_a_gain"),
    ({"grid": {"target.0.position": [[0.5, 0.0, 1.0], [0.5, 0.0]]}}, {}, "position"),
    ({"grid": {"target.0.orientation": [[0.0, -0.5, 0.0]]}}, {}, "unreachable|theta"),
    ({"n": 3}, {}, "only with a \\[sweep.random\\]"),
    ({"seeds": 3}, {}, "sensor seeds change nothing"),
    ({"seeds": [1, 1]}, {"estimator": "dcm"}, "repeated"),
    ({"grid": {}}, {}, "sweeps nothing"),
    ({"grdi": {}}, {}, "sweep.grdi: unknown key"),
    ({"grid": {"sim.step": [0.0007]}}, {}, "must divide"),
])
def test_bad_sweeps_are_named(sweep, extra, match):
    with pytest.raises(SweepError, match=match) as exc:
        _spec(sweep, **extra).runs()
    assert "\n" not in str(exc.value)


def test_cli_bad_sweep_exit_2(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text('name = "x"\nduration = 5.0\n[[target]]\nt_arrive = 4.0\n'
                 'position = [0.5, 0.0, 1.0]\norientation = [0.0, 0.6, 0.0]\n'
                 '[sweep.grid]\n"payload.0.mass" = [0.1]\n')
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "payload has 0 entries" in err and "\n" not in err
    assert not (tmp_path / "o").exists()  # refused before any run
    with pytest.raises(SweepError, match="no \\[sweep\\] table"):
        load_sweep("thesis")
    assert main(["sweep", "--missions", "2", "--n", "3"]) == 2
    assert main(["sweep"]) == 2


def test_simulate_flies_the_base_scenario_of_a_sweep_file(tmp_path, capsys):
    import tomllib

    f = tmp_path / "s.toml"
    f.write_text('name = "short"\nduration = 2.0\n[[target]]\nt_arrive = 1.5\n'
                 'position = [0.2, 0.0, 0.5]\norientation = [0.0, 0.6, 0.0]\n'
                 '[sweep.grid]\n"duration" = [1.8, 2.0]\n')
    from quadmanip.sweep.spec import load_base

    sc, had = load_base(f)
    assert had and sc.duration == 2.0
    data = tomllib.loads(f.read_text())
    assert "sweep" in data  # the file is untouched
    assert main(["simulate", str(f), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    assert "[sweep] table was ignored" in capsys.readouterr().out


@settings(max_examples=25, deadline=None)
@given(masses=st.lists(st.floats(0.01, 1.0), min_size=1, max_size=3, unique=True),
       b1=st.lists(st.floats(0.0, 0.05), min_size=1, max_size=3, unique=True),
       n=st.integers(1, 3), seed=st.integers(0, 2**31))
def test_runs_are_the_product_in_order(masses, b1, n, seed):
    spec = _spec({"n": n, "seed": seed, "grid": {"payload.0.mass": masses, "arm.b1": b1},
                  "random": {"duration": {"uniform": [11.0, 12.0]}}})
    runs = spec.runs(check=False)
    assert len(runs) == spec.n_runs == len(masses) * len(b1) * n
    expect = [(m, b) for m in masses for b in b1 for _ in range(n)]
    assert [(r.scenario.payload[0].mass, r.scenario.params.overrides["arm.b1"])
            for r in runs] == expect
    assert [r.cell for r in runs] == sorted(r.cell for r in runs)
    durations = [r.scenario.duration for r in runs[:n]]
    assert all(11.0 <= d <= 12.0 for d in durations)
    assert [r.scenario.duration for r in runs[-n:]] == durations  # common random numbers
