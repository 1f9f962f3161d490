"""Arms behind one interface.

- :mod:`.base`: the contract every arm meets (:class:`~nudgebot.robot.base.Robot`,
  :class:`~nudgebot.robot.base.RobotState`, :class:`~nudgebot.robot.base.Applied`);
- shared by both arms: :mod:`.chain` (their kinematic chains in numpy), :mod:`.reach` (which poses a
  chain reaches from rest), :mod:`.route` (the via poses of a route it can follow), :mod:`.limits`
  (joint-limit springs), :mod:`.posture` (the null-space posture torque), :mod:`.friction`,
  :mod:`.friction_fit`, :mod:`.momentum_observer` and :mod:`.contact_estimate` (the force estimate);
- :mod:`.iiwa`: the simulated KUKA iiwa14 in MuJoCo;
- :mod:`.franka`: the Franka FR3 through libfranka.
"""
