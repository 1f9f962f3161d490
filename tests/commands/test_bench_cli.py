"""The bench commands' own logic (the commands themselves run in tests/test_cli.py)."""

from nudgebot.commands.bench import wait_note


def test_a_run_that_waited_long_for_the_worker_gets_a_note():
    assert wait_note({"belief_wait_s": 0.04, "wall_time_s": 0.5}) is None  # 8 %: nothing to say
    note = wait_note({"belief_wait_s": 0.242, "wall_time_s": 0.692})
    assert note.startswith("note: the loop spent 0.242 s of its 0.692 s waiting for the belief worker")
    assert "\n" not in note
    assert wait_note({"belief_wait_s": 0.0, "wall_time_s": 0.3}) is None  # in-process: no worker
