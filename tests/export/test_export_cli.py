"""``quadmanip export-model``: files load from disk; bad input is one line, exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from quadmanip.cli import main

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")


def test_export_model_files_load(tmp_path):
    xml = tmp_path / "q.xml"
    urdf = tmp_path / "q.urdf"
    assert main(["export-model", "--format", "mjcf", "--payload-mass", "0.15", "-o",
                 str(xml)]) == 0
    assert main(["export-model", "--format", "urdf", "--params", "thesis_identified", "-o",
                 str(urdf)]) == 0
    m = mujoco.MjModel.from_xml_path(str(xml))
    assert m.body("payload").mass[0] == 0.15
    pm = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    assert pm.nv == 8
    np.testing.assert_allclose(pm.inertias[1].mass, 1.03)  # body + welded link 0
    assert not list(tmp_path.glob(".*part*"))  # no temporary file left


@pytest.mark.parametrize("args", [
    ["--format", "sdf", "-o", "{tmp}/q.sdf"],
    ["--format", "urdf", "-o", "{tmp}/missing/q.urdf"],
    ["--format", "urdf", "--payload-mass", "-1", "-o", "{tmp}/q.urdf"],
    ["--format", "urdf", "--params", "no_such_set", "-o", "{tmp}/q.urdf"],
])
def test_export_model_bad_input(args, tmp_path, capsys):
    rc = main(["export-model"] + [a.format(tmp=tmp_path) for a in args])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err, err
    assert not list(tmp_path.glob("q.*"))
