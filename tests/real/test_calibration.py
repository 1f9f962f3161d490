"""Calibration files: what `nudgebot calibrate` writes, `--calibration FILE` reads back; bad ones are one
line naming the file and the field."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.real.calibration import load_calibration, write_calibration
from nudgebot.robot.friction_fit import fit_friction


def test_a_written_calibration_reads_back_as_the_fit(tmp_path):
    t = np.arange(0.0, 5.0, 1e-3)[:, None]
    qd = 0.6 * np.sin(2 * np.pi * 0.4 * t + np.arange(7))  # (k, 7) rad/s
    residual = -0.8 * np.tanh(qd / 0.02) - 0.1 * qd
    fit = fit_friction(qd, residual)
    path = write_calibration(tmp_path / "lab.toml", fit, "a test arm")
    friction = load_calibration(path)
    np.testing.assert_allclose(friction.coulomb_nm, fit.friction.coulomb_nm, atol=1e-4)
    np.testing.assert_allclose(friction.viscous_nms_rad, fit.friction.viscous_nms_rad, atol=1e-4)
    assert friction.spread == fit.friction.spread and friction.source == "calibration lab"


@pytest.mark.parametrize("text, field", [
    ("[friction]\ncoulomb_nm = [1, 1]\nviscous_nms_rad = [0,0,0,0,0,0,0]\nmargin_nm = [0,0,0,0,0,0,0]\n"
     "spread = 0.1\nsticking_rad_s = 0.02\n", "friction.coulomb_nm"),
    ("[friction]\ncoulomb_nm = [1,1,1,1,1,1,-1]\nviscous_nms_rad = [0,0,0,0,0,0,0]\nmargin_nm = [0,0,0,0,0,0,0]\n"
     "spread = 0.1\nsticking_rad_s = 0.02\n", "coulomb_nm"),
    ("[friction]\ncoulomb_nm = [1,1,1,1,1,1,1]\n", "missing field"),
    ("[friction]\nspeed = 1\n", "unknown field"),
    ("friction = 3\n", "[friction]"),
    ("[friction\n", "invalid TOML"),
])
def test_a_bad_calibration_file_names_the_file_and_the_field(tmp_path, text, field):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(NudgebotError) as error:
        load_calibration(path)
    assert str(path) in str(error.value) and field in str(error.value)


def test_calibrate_on_the_simulated_iiwa_is_one_line_and_exit_2(tmp_path):
    done = subprocess.run([sys.executable, "-m", "nudgebot", "calibrate", "--robot", "sim", "--out",
                           str(tmp_path / "x.toml")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "franka:HOST" in done.stderr
