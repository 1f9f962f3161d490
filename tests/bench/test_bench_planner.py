"""The planner benchmark: real prompts through the real planner, accuracy that can fail."""

import pytest

from nudgebot.bench.planner import bench_planner, make_queries
from nudgebot.cli import main
from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.task.actions import Verb


def test_queries_follow_the_session_state():
    queries = make_queries(12)
    held = None
    for query in queries:
        assert query.state.robot_holding == held
        assert query.expected in query.state.valid_actions
        assert query.corrected_from in query.state.valid_actions and query.corrected_from != query.expected
        if query.expected.verb is Verb.PICK:
            held = query.expected.item
        elif query.expected.verb is Verb.PLACE:
            held = None
    assert len({q.state.robot_holding for q in queries}) > 1   # the walk picks things up


def test_right_replies_score_full_accuracy_and_prompts_carry_the_hint():
    queries = make_queries(4)
    backend = ScriptedBackend([q.expected.reply for q in queries])
    result = bench_planner(queries=4, backend=backend, quiet=True)
    assert result["accuracy"] == 1.0 and result["queries_run"] == 4
    assert all(r["correct"] and r["attempts"] == 1 for r in result["queries"])
    for request, query in zip(backend.requests, queries):
        assert f"corrected the robot to: {query.expected.text}" in request.messages[-1]["content"]
    assert len(backend.requests[-1].messages) == 2 * 3 + 1      # the chat grew by each query


def test_wrong_replies_lower_the_accuracy():
    queries = make_queries(4)
    backend = ScriptedBackend([q.corrected_from.reply for q in queries])
    result = bench_planner(queries=4, backend=backend, quiet=True)
    assert result["accuracy"] == 0.0
    assert [r["action"] for r in result["queries"]] == [q.corrected_from.text for q in queries]


def test_bad_query_count_is_refused(capsys):
    with pytest.raises(NudgebotError, match="queries"):
        bench_planner(queries=0, backend=ScriptedBackend([]))
    assert main(["bench", "planner", "--queries", "0"]) == 2
    assert "queries" in capsys.readouterr().err
    assert main(["bench", "planner", "--backend", "openai", "--method", "score"]) == 2


def test_scripted_backend_from_the_cli_is_not_offered(capsys):
    # the benchmark measures model backends; scripted is refused by argparse (exit 2)
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "planner", "--backend", "scripted"])
    assert exit_info.value.code == 2


class _Prefetching(ScriptedBackend):
    """A scripted backend that also keeps the requests it is asked to prefetch."""

    def __init__(self, replies):
        super().__init__(replies)
        self.prefetched = []

    def prefetch(self, request):
        self.prefetched.append(request)


def test_with_action_time_the_next_prompt_is_prefetched_as_a_session_predicts_it():
    queries = make_queries(5)
    backend = _Prefetching([q.expected.reply for q in queries])
    result = bench_planner(queries=5, backend=backend, quiet=True, action_s=0.02)
    assert result["accuracy"] == 1.0 and result["action_s"] == 0.02 and result["approach_seen_s"] == 0.01
    asked = backend.requests  # complete() calls, one per query
    # first the prediction with the person's approach unchanged, then, when it changed, the real one
    for k in range(1, 5):
        changed = queries[k].state.human_approaching != queries[k - 1].state.human_approaching
        mine = [r for r in backend.prefetched if len(r.messages) == len(asked[k].messages)]
        assert mine[-1] == asked[k] if changed else mine == [asked[k]]
        if changed:
            assert len(mine) == 2 and mine[0] != asked[k]
    # worst case: the change is seen only at the query, so the one prefetch missed it
    backend = _Prefetching([q.expected.reply for q in queries])
    bench_planner(queries=5, backend=backend, quiet=True, action_s=0.02, approach_seen_s=1.0)
    assert len(backend.prefetched) == 4
    with pytest.raises(NudgebotError, match="action_s"):
        bench_planner(queries=2, backend=ScriptedBackend([]), action_s=-1.0)
