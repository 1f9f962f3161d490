"""The simulated kitchen: the world of objects around the simulated iiwa, the simulated person, and\na session wired from a scenario (:mod:`.build`)."""
