"""Benchmarks: the belief update against pfilter (:mod:`.belief`), the closed loop's real-time factor
(:mod:`.sim`), a planner backend's latency and accuracy (:mod:`.planner`). `nudgebot bench` runs them."""
