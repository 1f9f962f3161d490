"""The closed loop: :class:`~nudgebot.session.session.Session` and the parts only it uses (its
configuration, correction watch and response, stall watch, event log, trace, snapshot, summary).

Its three parts: the control loop (:mod:`.session`, its rates in one table), the action executor
(:mod:`.executor`) and, from outside, in simulation only, a harness (:class:`~nudgebot.session.interfaces.Harness`:
the one external-wrench source and the physics step). A session sees interfaces only: a robot, a world of
object poses and holdings, and that harness. It imports neither MuJoCo nor :mod:`nudgebot.sim`.
"""
