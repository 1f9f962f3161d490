"""Arms behind one interface.

- :mod:`.base`: :class:`~nudgebot.robot.base.Robot`, :class:`~nudgebot.robot.base.RobotState`, :class:`~nudgebot.robot.base.Applied`;
- :mod:`.mujoco_iiwa`: the simulated KUKA iiwa14 (MuJoCo), with :mod:`.iiwa14` (its model), :mod:`.posture`
  (null-space posture torque);
- :mod:`.chain` (the iiwa's and the FR3's kinematics in numpy), :mod:`.reach` (which poses they reach
  from rest) and :mod:`.route` (the via poses of a route they can follow).
"""
