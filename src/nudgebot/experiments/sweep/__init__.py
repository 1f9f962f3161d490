"""Robustness at scale: randomized push and bump cases, each a headless closed-loop episode, on Ray.

cases.py draws a case from the sweep's seed and its id; episode.py runs one and says what happened;
engine.py runs many on Ray or serially; run.py writes results.jsonl and summary.json; aggregate.py the
totals; report.py report.md and its figures; progress.py the line on stderr. The command is
``nudgebot sweep`` (nudgebot.commands.sweep); docs/sweep.md has the figures.
"""
