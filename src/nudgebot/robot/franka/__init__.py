"""The Franka FR3 through libfranka: the arm behind :class:`nudgebot.robot.base.Robot` (:mod:`.arm`),
pylibfranka's import and errors (:mod:`.lib`), its limits and torque shaping (:mod:`.safety`), its
kinematics (:mod:`.kinematics`) and reach (:mod:`.reach`), the Franka Hand (:mod:`.hand`, in a process of
its own: :mod:`.hand_process`) and the loop thread's real-time scheduling (:mod:`.realtime`)."""
