"""The particle filter over DS parameters and its parts.

- :mod:`.filter`: :class:`~nudgebot.belief.filter.BeliefFilter` (predict, weigh, estimate, resample);
- :mod:`.kernels`: the vectorised noise bank and twist likelihood it runs on;
- :mod:`.estimate`: one update's read-out (estimate, ESS, mass per candidate);
- :mod:`.worker`: the same filter in a child process, one belief period behind;
- :mod:`.hand_intent`: the filter configured to tell which object a person's hand approaches.
"""
