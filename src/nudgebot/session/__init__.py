"""The closed loop: :class:`~nudgebot.session.session.Session` and the parts only it uses (its
configuration, correction watch and response, stall watch, event log, trace, snapshot, summary).

A session sees interfaces only: a robot, a world of object poses and holdings, and in simulation a
physics stepper and a person. It imports neither MuJoCo nor :mod:`nudgebot.sim`.
"""
