"""Runs kept for later: the arm's shape from its own model, and sessions recorded for Rerun.

- :mod:`nudgebot.record.arm_model`: an arm's MuJoCo model, its shown geoms, body poses for joint angles
  (the viewer's 3D scene uses it too);
- :mod:`nudgebot.record.rerun_log`: a session as a ``.rrd`` file (Rerun, an optional extra).
"""
