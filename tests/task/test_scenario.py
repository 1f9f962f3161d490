import pytest

from nudgebot.errors import NudgebotError
from nudgebot.scenario import builtin_scenarios, load_scenario, resolve_scenario

GOOD = '''scene = "kitchen"
[robot]
holding = "cooking pot"
[planner]
backend = "scripted"
replies = ["# Move ; on the counter &", "# Place ; on the counter &"]
[[human.push]]
when = "move 'on the counter'"
to = "on the stove"
force_n = 15.0
after_s = 0.5
duration_s = 0.15
[[human.hand]]
at_s = 0.0
toward = "beans"
[run]
duration_s = 20.0
seed = 0
'''


def test_the_documented_example_loads(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    scenario = load_scenario(path)
    assert scenario.scene.robot_holding == "cooking pot"
    assert scenario.pushes[0].to == "on the stove" and scenario.pushes[0].duration_s == 0.15
    assert scenario.pushes[0].when.text == "move 'on the counter'"
    assert scenario.hand[0].toward == "beans"
    assert scenario.run.duration_s == 20.0 and scenario.planner.replies[0] == "# Move ; on the counter &"


def test_a_bump_may_have_a_direction_instead_of_an_object(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace('to = "on the stove"\n', "").replace("duration_s = 0.15", "duration_s = 0.15\n"
                                                                     "direction = [0.0, -3.0, 4.0]"))
    rule = load_scenario(path).pushes[0]
    assert rule.direction == pytest.approx((0.0, -0.6, 0.8))      # unit length, world
    assert rule.to == "on the counter"                             # the action's own object names it


def test_builtin_scenarios_all_load():
    names = builtin_scenarios()
    assert {"push_to_stove", "bump", "pick_and_place"} <= set(names)
    for name in names:
        assert resolve_scenario(name).name == name


@pytest.mark.parametrize("old, new, message", [
    ('to = "on the stove"', 'to = "on the moon"', "human.push\\[0\\].to: unknown object 'on the moon'"),
    ("when = \"move 'on the counter'\"", "when = \"juggle 'on the counter'\"", "human.push\\[0\\].when: unknown action"),
    ("when = \"move 'on the counter'\"", "when = \"move 'attic'\"", "unknown object 'attic'"),
    ("force_n = 15.0", "force_n = -3.0", "force_n: expected a number > 0"),
    ("force_n = 15.0", "force_n = nan", "force_n: expected a finite number"),
    ("force_n = 15.0", "force_n = inf", "force_n: expected a finite number"),
    ("after_s = 0.5", "after_s = -1", "after_s: expected a number >= 0"),
    ("duration_s = 20.0", "duration_s = 0", "run.duration_s: expected a number > 0"),
    ('backend = "scripted"', 'backend = "gpt"', "planner.backend: expected one of"),
    ('toward = "beans"', 'toward = "pizza"', "human.hand\\[0\\].toward: unknown object"),
    ("seed = 0", "seed = -2", "run.seed"),
    ('[robot]\nholding = "cooking pot"', '[robot]\nholding = "cooking pot"\ncolour = "red"', "robot: unknown field"),
    ('scene = "kitchen"', 'scene = "kitchen"\n[[objects]]\nname = "shelf"\ncategory = "B"\nposition = [1.5, 0.0, 0.0]',
     "objects\\[0\\].position: 'shelf' at \\[1.5, 0.0, 0.0\\] is outside the iiwa's reach for place, move, tilt, untilt"),
    ("duration_s = 0.15", "duration_s = 0.15\ndirection = [0, 0]", "human.push\\[0\\].direction: expected 3 numbers"),
    ("duration_s = 0.15", "duration_s = 0.15\ndirection = [0, 0, 0]", "direction: expected a nonzero vector"),
    ("duration_s = 0.15", "direction = [1, 0, 0]", "direction: only a bump has a fixed direction"),
])
def test_bad_scenarios_are_refused_with_one_line_naming_the_field(tmp_path, old, new, message):
    assert old in GOOD
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(NudgebotError, match=message) as info:
        load_scenario(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_unknown_builtin_names_the_valid_ones():
    with pytest.raises(NudgebotError, match="expected one of"):
        resolve_scenario("no_such_scenario")
