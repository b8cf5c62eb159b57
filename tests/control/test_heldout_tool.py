"""tools/heldout.py: the held-out check's figures (issue 11), reproducible."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

from quadmanip.control.tuning import MissionScore

TOOL = Path(__file__).resolve().parents[2] / "tools" / "heldout.py"


@pytest.fixture(scope="module")
def heldout():
    if not TOOL.exists():
        pytest.skip("tools/heldout.py is not part of this install")
    spec = importlib.util.spec_from_file_location("heldout", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_summary_counts_and_distribution(heldout):
    scores = [MissionScore("completed", False, 0.01, 0.005),
              MissionScore("completed", False, 0.03, 0.001),  # outside 2 cm
              MissionScore("completed", True, 0.005, 0.001),  # > 1 m off after arrival
              MissionScore("lost", True, math.inf, math.inf),
              MissionScore("diverged", True, math.inf, math.inf)]
    s = heldout.summarise(scores)
    assert (s["missions"], s["completed"], s["lost"], s["run_lost"], s["diverged"]) == (
        5, 3, 3, 1, 1)
    assert s["within_pct"] == pytest.approx(20.0)  # only the first: failed ones never count
    assert s["pos_m"][0] == pytest.approx(0.03) and math.isinf(s["pos_m"][2])


def test_one_mission_end_to_end(heldout, tmp_path, capsys):
    out = tmp_path / "h.json"
    assert heldout.main(["--seed", "2000", "--missions", "1", "--controller", "fbl",
                         "--workers", "1", "--out", str(out)]) == 0
    assert "fbl: completed 1/1, lost 0" in capsys.readouterr().out
    rep = json.loads(out.read_text())
    assert rep["controllers"]["fbl"]["per_mission"][0]["index"] == 0
    assert heldout.main(["--missions", "0"]) == 2
