import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.task.scene import Scene, SceneObject, kitchen, load_scene, scene_from_mapping


def test_kitchen_has_the_papers_objects_in_their_categories():
    scene = kitchen()
    assert {o.name for o in scene.of_category("A")} == {"gallon of water", "cooking pot", "cutting board"}
    assert {o.name for o in scene.of_category("B")} == {"on the stove", "in the sink", "on the counter"}
    assert {o.name for o in scene.of_category("C")} == {"lettuce", "chicken breast", "beans"}
    stove, counter = scene["on the stove"].position_array, scene["on the counter"].position_array
    assert np.linalg.norm(stove - counter) > 0.3


def test_scene_file_round_trip(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text('scene = "kitchen"\n[[objects]]\nname = "frying pan"\ncategory = "A"\nposition = [0.5, 0.3, 0.0]\n'
                    'heavy = true\n[robot]\nholding = "frying pan"\n')
    scene = load_scene(path)
    assert scene["frying pan"].heavy and scene.robot_holding == "frying pan"
    assert "beans" in scene


@pytest.mark.parametrize("body, message", [
    ('[[objects]]\nname = "x"\ncategory = "D"\nposition = [0.5, 0, 0]\n', "category expected one of A, B, C"),
    ('[[objects]]\nname = "x"\ncategory = "A"\nposition = [0.5, 0]\n', "position expected"),
    ('[[objects]]\nname = "x"\ncategory = "A"\nposition = [0.5, "a", 0]\n', "position expected"),
    ('[[objects]]\nname = "x"\ncategory = "A"\nposition = [0.5, nan, 0]\n', "position expected"),
    ('[[objects]]\nname = "x"\ncategory = "A"\nposition = [3.0, 0, 0]\n',
     "objects\\[0\\].position: 'x' at \\[3.0, 0.0, 0.0\\] is outside the iiwa's reach for pick, move .*beyond the iiwa's reach"),
    ('[[objects]]\nname = "x"\ncategory = "C"\nposition = [0.3, 0.1, 0]\n',
     "objects\\[0\\].position: 'x' at \\[0.3, 0.1, 0.0\\] is outside the iiwa's reach for move .*too close to the iiwa's shoulder"),
    ('[[objects]]\nname = "x"\ncategory = "A"\n', "missing field 'position'"),
    ('[[objects]]\nname = "x"\ncategory = "A"\nposition = [0.5, 0, 0]\ncolour = 1\n', "unknown field"),
    ('scene = "garage"\n', "scene expected one of"),
    ('scene = "kitchen"\n[robot]\nholding = "spoon"\n', "unknown object 'spoon'"),
    ('scene = "kitchen"\n[robot]\nholding = "beans"\n', "only category-A items can be held"),
    ('scene = "kitchen"\n[[objects]]\nname = "x"\n', "missing field"),
    ('objects = 3\n', "objects expected an array"),
    ('', "the file is empty; expected a TOML scene file"),
    ('# only a comment\n', "expected scene"),
    ('scene = [\n', "invalid TOML"),
])
def test_malformed_scene_files_name_the_field(tmp_path, body, message):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    with pytest.raises(NudgebotError, match=message) as info:
        load_scene(path)
    assert "\n" not in str(info.value).strip()


def test_missing_file():
    with pytest.raises(NudgebotError, match="file not found"):
        load_scene("/nonexistent/scene.toml")


def test_holdings_and_moves_make_new_snapshots():
    scene = kitchen()
    held = scene.with_holdings(robot="cooking pot")
    assert scene.robot_holding is None and held.robot_holding == "cooking pot"
    moved = scene.with_position("cooking pot", (0.4, 0.4, 0.0))
    assert moved["cooking pot"].position == (0.4, 0.4, 0.0) and scene["cooking pot"].position != (0.4, 0.4, 0.0)
    with pytest.raises(NudgebotError, match="both hold"):
        scene.with_holdings(robot="cooking pot", human="cooking pot")
    with pytest.raises(NudgebotError, match="duplicate"):
        Scene((SceneObject("a", "A", (0.5, 0, 0)), SceneObject("a", "B", (0.5, 0.1, 0))))
    with pytest.raises(NudgebotError, match="must not contain"):
        SceneObject("a;b", "A", (0.5, 0, 0))


def test_mapping_requires_a_table():
    with pytest.raises(NudgebotError, match="expected a table"):
        scene_from_mapping([1, 2])
