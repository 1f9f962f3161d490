"""Confidence-based variable impedance: the confidence monitor, the damping law and its feed-forward.

Pure mathematics on the arm's state (no robot, no simulator): :mod:`.confidence`, :mod:`.impedance`,
:mod:`.feedforward`.
"""
