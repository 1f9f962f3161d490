"""Arms behind one interface.

- :mod:`.base`: :class:`~nudgebot.robot.base.Robot`, :class:`~nudgebot.robot.base.RobotState`, :class:`~nudgebot.robot.base.Applied`;
- :mod:`.mujoco_iiwa`: the simulated KUKA iiwa14 (MuJoCo), with :mod:`.iiwa14` (its model), :mod:`.posture`
  (null-space posture torque) and :mod:`.reach` (which poses it reaches from rest).
"""
