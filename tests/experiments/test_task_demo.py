"""Any task file through the demo: the arm's reach checked at load, the planner's own proposals per step,
memory off and hint side by side, and bad files refused on the command line."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from nudgebot.errors import NudgebotError
from nudgebot.experiments.compare_memory import run_compare_memory
from nudgebot.experiments.demo import run_demo
from nudgebot.experiments.proposals import ProposalLog, StepProposal, proposal_figures, rank_of
from nudgebot.task.actions import SemanticAction
from nudgebot.task.task_file import Task, load_task, resolve_task, task_from_mapping
from nudgebot.task.task_reach import check_task_reach

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tasks"
STOVE = SemanticAction.parse_text("place 'on the stove'")


def test_a_step_the_simulated_arm_cannot_reach_is_refused_naming_it():
    # the loader refuses such an object, so the scene is changed after loading: the cutting board where
    # the old kitchen had it, too near the shoulder for a hand pointing down
    task = task_from_mapping({"scene": "kitchen", "steps": [{"action": "pick 'cooking pot'"},
                                                            {"action": "place 'on the stove'"},
                                                            {"action": "pick 'cutting board'"}]})
    task = Task(task.name, task.scene.with_position("cutting board", (0.38, -0.12, 0.0)), task.steps)
    with pytest.raises(NudgebotError, match=r"^t\.toml: steps\[2\]\.action: pick 'cutting board' is too close to "
                                            r"the iiwa's shoulder"):
        check_task_reach(task, where="t.toml")


def test_a_task_that_picks_the_cutting_board_loads_and_completes(tmp_path):
    path = tmp_path / "board.toml"
    path.write_text('name = "board to the sink"\nscene = "kitchen"\n'
                    '[[steps]]\naction = "pick \'cutting board\'"\n[[steps]]\naction = "place \'in the sink\'"\n')
    task = check_task_reach(load_task(path))
    summary = run_demo(tmp_path / "out", episodes=1, backend_name="scripted", memory="off", task=task, plots=False,
                       backend_options={"replies": ["# Pick ; cutting board &", "# Place ; in the sink &"]},
                       stream=open(tmp_path / "log.txt", "w"))
    episode = summary["episodes"][0]
    assert episode["completed"] and episode["steps_done"] == 2 and episode["corrections"] == [], episode


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")) + ["cooking_beans", "co_carry_pot"], ids=str)
def test_the_shipped_tasks_are_within_the_simulated_arms_reach(path):
    task = resolve_task(str(path))
    assert check_task_reach(task) is task


def test_rank_of_the_wanted_reply_among_the_scored_ones():
    assert rank_of(STOVE, {"# Place ; on the stove &": -1.0, "# Move ; beans &": -0.5, "# Pick ; x &": -3}) == (2, 3)
    assert rank_of(STOVE, {"# Place ; on the stove &": -1.0, "# Move ; beans &": -1.0}) == (1, 2)  # a tie
    assert rank_of(STOVE, {"# Move ; beans &": -1.0}) == (None, 1)
    assert rank_of(STOVE, None) == (None, None)


def test_the_proposal_log_keeps_the_first_reply_of_each_step():
    task = resolve_task("cooking_beans").first(3)
    progress = {"n": 0}
    log = ProposalLog(task.steps, lambda: progress["n"])
    reply = {"type": "planner_reply", "t": 0.0, "source": "llm", "hinted": False}
    log({**reply, "action": "move 'beans'", "scores": {"# Pick ; cooking pot &": -2.0, "# Move ; beans &": -1.0}})
    log({**reply, "action": "pick 'cooking pot'"})      # a second decision of the same step: ignored
    progress["n"] = 1
    log({"type": "action_completed", "t": 1.0, "action": "pick 'cooking pot'"})
    log({**reply, "action": "place 'on the stove'", "hinted": True})
    first, second, third = log.proposals
    assert (first.proposal, first.rank, first.choices, first.right) == ("move 'beans'", 2, 2, False)
    assert second.right and not second.unaided and second.rank is None
    assert third.proposal is None and not third.right
    figures = proposal_figures(log.proposals)
    assert figures["unaided_share"] == 0.0 and figures["first_proposal_share"] == round(1 / 3, 4)
    assert figures["ranks"] == [2, None, None]
    with pytest.raises(NudgebotError, match="StepProposal.source"):
        StepProposal(0, "x", "x", "oracle")


def test_the_proposal_log_puts_each_correction_at_the_step_wanted_then():
    # rinse and boil wants pick 'cooking pot' twice: the step, not the action, names a correction
    task = resolve_task("examples/tasks/rinse_and_boil.toml")
    twice = [i for i, step in enumerate(task.steps) if step.wanted == task.steps[0].wanted]
    assert len(twice) == 2
    progress = {"n": 0}
    log = ProposalLog(task.steps, lambda: progress["n"])
    for index in twice:
        progress["n"] = index
        log({"type": "correction_detected", "t": float(index), "to": task.steps[index].wanted.text})
    log({"type": "planner_reply", "t": 9.0, "action": "x", "source": "llm"})   # not a correction
    assert log.corrected_steps == twice


@pytest.mark.slow
def test_the_demo_tells_what_the_planner_proposed_by_itself_from_what_memory_gave_it(tmp_path):
    # a planner that always proposes the same wrong action: episode 2's right first proposals come from memory
    summary = run_demo(tmp_path, episodes=2, backend_name="scripted", memory="override", steps=3,
                       backend_options={"replies": ["# Move ; in the sink &"], "repeat_last": True},
                       episode_time_s=120, plots=False)
    first, second = summary["episodes"]
    assert [p["proposal"] for p in first["proposals"]] == ["move 'in the sink'"] * 3
    assert [p["source"] for p in second["proposals"]] == ["memory"] * 3
    assert [p["right"] for p in second["proposals"]] == [True] * 3
    assert summary["unaided_share_per_episode"] == [0.0, 0.0]
    assert summary["first_proposal_share_per_episode"] == [0.0, 1.0]
    assert first["ranks"] == [None] * 3   # the scripted backend ranks nothing
    report = (tmp_path / "report.md").read_text()
    assert "What the planner proposed by itself" in report and "| 1 | pick 'cooking pot' | ✘ move 'in the sink'" in report


@pytest.mark.slow
def test_compare_memory_runs_off_and_hint_into_their_folders_and_puts_them_side_by_side(tmp_path):
    task = load_task(EXAMPLES / "rinse_and_boil.toml")
    summary = run_compare_memory(tmp_path, task=task, episodes=1, backend_name="scripted", steps=2,
                                 backend_options={"replies": ["# Pick ; cooking pot &", "# Move ; on the counter &"],
                                                  "repeat_last": True},
                                 episode_time_s=120, plots=False, stream=open("/dev/null", "w"))
    assert [row["memory"] for row in summary["rows"]] == ["off", "hint"]
    for mode in ("off", "hint"):
        run = json.loads((tmp_path / f"memory-{mode}" / "summary.json").read_text())
        assert run["memory"] == mode and run["task_name"] == "rinse and boil"
        assert run["steps_done_per_episode"] == [2] and run["corrections_per_episode"] == [1]
        assert run["unaided_share_per_episode"] == [0.5]
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(json.dumps(summary))
    report = (tmp_path / "report.md").read_text()
    assert "| off | [1] | 2/2 | 50% | 50% |" in report and "| hint | [1] | 2/2 | 50% | 50% |" in report
    assert "| 2 | place 'in the sink' | — | — |" in report


@pytest.mark.parametrize("body, field", [
    ('scene = "kitchen"\nstep = 1\n', "task: unknown field(s) ['step']"),
    ('scene = "kitchen"\n[[steps]]\naction = "pick \'cooking pot\'"\n[[steps]]\naction = "fly \'beans\'"\n',
     "steps[1].action: unknown action 'fly'"),
    ('scene = "kitchen"\n[[objects]]\nname = "cutting board"\ncategory = "A"\nposition = [0.38, -0.12, 0.0]\n'
     '[[steps]]\naction = "pick \'cutting board\'"\n',
     "task: objects[0].position: 'cutting board' at [0.38, -0.12, 0.0] is outside the iiwa's reach for pick, move, tilt, untilt"),
])
def test_a_bad_task_file_on_the_command_line_is_one_line_and_exit_2(tmp_path, body, field):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    result = subprocess.run([sys.executable, "-m", "nudgebot", "demo", "--task", str(path), "--out",
                             str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"nudgebot: error: {path}: {field}"), result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_fig_1_the_pot_carried_together_is_steered_to_the_stove_and_the_next_episode_goes_there(tmp_path):
    # a planner that heads for the cutting board every time: the person steers the pot to the stove in
    # episode 1, and memory gives the stove in episode 2
    summary = run_demo(tmp_path, episodes=2, backend_name="scripted", memory="override", task=resolve_task("co_carry_pot"),
                       backend_options={"replies": ["# Move ; cutting board &"], "repeat_last": True},
                       episode_time_s=60, plots=False, stream=open(tmp_path / "log.txt", "w"))
    first, second = summary["episodes"]
    assert [(c["from"], c["to"]) for c in first["corrections"]] == [("move 'cutting board'", "place 'on the stove'")]
    assert second["corrections"] == [] and first["completed"] and second["completed"]
    for episode in (first, second):
        carried = episode["human_effort"]["co_carry"]
        assert carried["carried_s"] > 1.0 and 0.3 * 29.43 < carried["mean_lift_n"] < 0.5 * 29.43
    assert "the person carried with the robot" in (tmp_path / "report.md").read_text()
