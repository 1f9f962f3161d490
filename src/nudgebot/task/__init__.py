"""The task: objects and holdings (:mod:`.scene`), the semantic actions and their DS attractors
(:mod:`.actions`), what the planner is told and the state an action ends in (:mod:`.state`), and
scenario files (:mod:`.scenario`).
"""
