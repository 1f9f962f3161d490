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


PAN = '\n[[objects]]\nname = "{name}"\ncategory = "A"\nposition = [0.5, 0.3, 0.0]'


@pytest.mark.parametrize("old, new, message", [
    ('backend = "scripted"', 'backend = "openai"\ntimeout_s = "20"', r"planner.timeout_s: expected a number of seconds > 0"),
    ('backend = "scripted"', 'backend = "openai"\ntimeout_s = 0', r"planner.timeout_s: expected a number of seconds > 0"),
    ('backend = "scripted"', 'backend = "openai"\nbase_url = 5', r"planner.base_url: expected a non-empty line of text"),
    ('backend = "scripted"', 'backend = "openai"\nbase_url = "127.0.0.1:8000"',
     r"planner.base_url: expected an http:// or https:// URL"),
    ('backend = "scripted"', 'backend = "openai"\nbase_url = "http://u:hunter2@[::1/v1"', r"planner.base_url: not a URL"),
    ('backend = "scripted"', 'backend = "openai"\napi_key_env = 5', r"planner.api_key_env: expected the name of an "),
    ('backend = "scripted"', 'backend = "openai"\nmodel = ""', r"planner.model: expected a non-empty line"),
    ('backend = "scripted"', 'backend = "local"\nmodel_path = 5', r"planner.model_path: expected a non-empty line"),
    ('backend = "scripted"', 'backend = "local"\nmodel_path = "/no/such/model.gguf"',
     r"planner.model_path: file not found: '/no/such/model.gguf'; expected a GGUF model file"),
    ('backend = "scripted"', 'backend = "local"\nmethod = "beam"', r"planner.method: expected one of score, grammar"),
    ('backend = "scripted"', 'backend = "openai"\nmodel_path = "m.gguf"',
     r"planner.model_path: an option of the local backend, but planner.backend is 'openai'"),
    ('backend = "scripted"', 'backend = "scripted"\ntemperature = 1', r"planner: unknown field 'temperature'"),
    ('replies = ["# Move', 'replies = ["\\u001b[2J# Move', r"planner.replies\[0\]: expected printable text"),
    ('to = "on the stove"\n', '', r"human.push\[0\].to: missing; expected an object name, one of \["),
    ("when = \"move 'on the counter'\"\n", '', r"human.push\[0\].when: missing; expected an action like"),
    ('toward = "beans"\n', '', r"human.hand\[0\].toward: missing; expected an object name"),
    ('scene = "kitchen"', 'scene = "kitchen"' + PAN.format(name="pan\\u0000"),
     r"objects\[0\]: object name: expected printable characters only \(no control characters\), got 'pan\\x00'"),
    ('scene = "kitchen"', 'scene = "kitchen"' + PAN.format(name="\\u001b[31mpan"), r"got '\\x1b\[31mpan'"),
    ('scene = "kitchen"', 'scene = "kitchen"' + PAN.format(name="pan ") , r"expected no spaces at its start or end"),
    ('scene = "kitchen"', 'scene = "kitchen"' + PAN.format(name="pan") + PAN.format(name="pan"),
     r"objects\[1\].name: 'pan' is objects\[0\]'s name too; expected unique names"),
    ('to = "on the stove"\nforce_n = 15.0\nafter_s = 0.5\nduration_s = 0.15',
     'to = "cooking pot"\nforce_n = 15.0\nafter_s = 0.5',
     r"human.push\[0\].to: 'cooking pot' is what the robot holds when it starts move 'on the counter' "
     r"\(planner.replies\[0\]\): a push toward its own held object never ends"),
    ('scene = "kitchen"', 'scene = []', r"scene expected one of \['kitchen'\], got \[\]"),
])
def test_every_field_is_checked_at_load_with_file_and_field(tmp_path, old, new, message):
    assert old in GOOD
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(NudgebotError, match=message) as info:
        load_scenario(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text and "\x1b" not in text and "\x00" not in text
    assert "hunter2" not in text


def test_a_bump_toward_the_held_object_and_a_push_after_a_pick_load(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text(GOOD.replace('to = "on the stove"', 'to = "cooking pot"', 1))  # a bump: it ends by itself
    assert load_scenario(path).pushes[0].to == "cooking pot"
    # the robot holds nothing when the push's action starts: it picks the pot only later in the script
    path.write_text(GOOD.replace('[robot]\nholding = "cooking pot"\n', '').replace(
        'replies = ["# Move ; on the counter &", "# Place ; on the counter &"]',
        'replies = ["# Move ; on the counter &", "# Pick ; cooking pot &"]').replace(
        'to = "on the stove"\nforce_n = 15.0\nafter_s = 0.5\nduration_s = 0.15', 'to = "cooking pot"'))
    assert load_scenario(path).pushes[0].duration_s is None


def test_the_backend_options_of_a_file_reach_the_backend_checked(tmp_path, monkeypatch):
    monkeypatch.delenv("NUDGEBOT_TEST_UNSET_KEY", raising=False)
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace('backend = "scripted"', 'backend = "openai"\nbase_url = "http://127.0.0.1:9/v1"\n'
                                 'api_key_env = "NUDGEBOT_TEST_UNSET_KEY"\ntimeout_s = 7\nmodel = "m"', 1))
    settings = load_scenario(path).planner
    assert settings.options == {"base_url": "http://127.0.0.1:9/v1", "api_key_env": "NUDGEBOT_TEST_UNSET_KEY",
                                "timeout_s": 7.0, "model": "m"}
    from nudgebot.planner.backends import create

    backend = create(settings.backend, **settings.options)
    assert backend.timeout_s == 7.0 and backend.url == "http://127.0.0.1:9/v1"
    backend.close()
