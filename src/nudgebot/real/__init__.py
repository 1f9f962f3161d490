"""The loop on a real arm: a session whose robot is an arm adapter (:mod:`nudgebot.robot.franka.arm`), whose
world is the scenario's calibrated object poses, and whose person is the one touching the arm."""
