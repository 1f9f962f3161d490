"""What `nudgebot` exits with (README, "Exit codes")."""

OK = 0
BAD_INPUT = 2          # a NudgebotError: bad file, flag, server address, …; one line on stderr
NOTHING_DONE = 3       # a run whose planner never produced a usable action, a demo in which no episode completed
INTERRUPTED = 130      # Ctrl-C
