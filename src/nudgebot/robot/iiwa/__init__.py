"""The simulated KUKA LBR iiwa 14: its shipped MJCF and names (:mod:`.model`), and the arm in MuJoCo
behind :class:`nudgebot.robot.base.Robot` (:mod:`.arm`)."""
