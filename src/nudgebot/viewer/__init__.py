"""Browser view: the arm in 3D from its own model, the belief, the planner; push the robot with the mouse.

- :mod:`nudgebot.viewer.drag`: the mouse as a bounded, damped spring on the end effector;
- :mod:`nudgebot.viewer.runner`: the sim thread, real time, rebuilt on a backend switch;
- :mod:`nudgebot.viewer.guard`: which requests it takes (Host, Origin, JSON, the run's token);
- :mod:`nudgebot.viewer.server`: the stdlib HTTP server (page, the arm's model, Server-Sent Events, drag endpoints);
- ``static/``: the page (``scene3d.js``: the three.js scene and its drag; three.js vendored in ``vendor/``);
- :mod:`nudgebot.commands.view`: ``nudgebot view``.
"""
