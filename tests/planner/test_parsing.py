"""Reply parsing: tolerant of form, strict about which action; never raises."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nudgebot.planner.parsing import MAX_SCAN_CHARS, parse_reply
from nudgebot.task.actions import SemanticAction, Verb, valid_actions
from nudgebot.task.scene import kitchen

HOLDING_POT = tuple(valid_actions(kitchen().with_holdings(robot="cooking pot")))
EMPTY_HAND = tuple(valid_actions(kitchen()))
STOVE = SemanticAction(Verb.PLACE, "on the stove")


@pytest.mark.parametrize("reply", [
    "# Place ; on the stove &",
    "#Place;on the stove&",
    "#   place   ;   on the stove    &",
    "# PLACE ; On The Stove &",
    "# Place ; 'on the stove' &",
    "# Place ; \u2018on the stove\u2019 &",
    "# Place ; \u201con the stove\u201d &",
    '# Place ; "on the stove" &',
    "# Place ; `on the stove`. &",
    "# Place ; on  the\tstove &",
    "# Place ; onthestove &",
    "Reasoning: the human wants the pot heated.\n# Place ; on the stove &",
    "# Place ; on the stove &\nReasoning: 1. the pot goes on the stove.",
    "## Reasoning\nThe pot should be heated.\n\n**Action:** # Place ; on the stove & (done)",
])
def test_accepts_tolerated_forms(reply):
    result = parse_reply(reply, HOLDING_POT)
    assert result.action == STOVE, result.reason
    assert result.reason.startswith("ok")


def test_missing_final_ampersand_at_end_is_accepted_and_reported():
    result = parse_reply("I will heat it.\n# Place ; on the stove   \n  ", HOLDING_POT)
    assert result.action == STOVE
    assert "missing final '&'" in result.reason


def test_missing_ampersand_before_more_text_is_rejected():
    result = parse_reply("# Place ; on the stove\nReasoning: heat the pot.", HOLDING_POT)
    assert result.action is None
    assert "does not end with '&'" in result.reason


def test_verb_aliases():
    assert parse_reply("# Pick up ; cooking pot &", EMPTY_HAND).action == SemanticAction(Verb.PICK, "cooking pot")
    assert parse_reply("# co carry ; gallon of water &",
                       (SemanticAction(Verb.CO_CARRY, "gallon of water"),)).action.verb is Verb.CO_CARRY


def test_first_command_counts_and_later_ones_are_reported():
    result = parse_reply("# Place ; on the stove &\n# Place ; on the counter &", HOLDING_POT)
    assert result.action == STOVE
    assert "ignored 1 further command" in result.reason


def test_second_command_on_the_same_line_is_reported():
    result = parse_reply("# Place ; on the stove & # Place ; on the counter &", HOLDING_POT)
    assert result.action == STOVE and "ignored 1 further command" in result.reason
    assert result.command == "# Place ; on the stove &"


def test_first_command_invalid_is_a_rejection_even_if_a_later_one_is_valid():
    result = parse_reply("# Pick ; gallon of water &\n# Place ; on the stove &", HOLDING_POT)
    assert result.action is None
    assert "'pick' is not available on 'gallon of water'" in result.reason


def test_existing_object_with_unavailable_verb_names_what_is_available():
    result = parse_reply("# Pick ; on the stove &", EMPTY_HAND)
    assert result.action is None
    assert "'pick' is not available on 'on the stove'" in result.reason
    assert "move 'on the stove'" in result.reason


def test_unknown_object_names_the_items():
    result = parse_reply("# Place ; on the fridge &", HOLDING_POT)
    assert result.action is None
    assert "no available action on 'on the fridge'" in result.reason
    assert "'on the counter'" in result.reason


def test_unknown_verb():
    result = parse_reply("# Circular ; cooking pot &", HOLDING_POT)
    assert result.action is None
    assert "unknown verb 'Circular'" in result.reason and "co-carry" in result.reason


@pytest.mark.parametrize("reply, expected", [
    ("", "empty reply"),
    ("   \n\t", "empty reply"),
    ("I think the pot should go on the stove.", "no command found"),
    ("# Place on the stove &", "no command found"),
    ("# Place ; &", "no item after ';'"),
])
def test_rejections_say_what_was_expected(reply, expected):
    result = parse_reply(reply, HOLDING_POT)
    assert result.action is None
    assert expected in result.reason
    assert "#" in result.reason  # every rejection shows the form expected


def test_huge_reply_without_command_is_rejected_quickly():
    result = parse_reply("blah " * 1_000_000, HOLDING_POT)
    assert result.action is None
    assert f"first {MAX_SCAN_CHARS} characters" in result.reason


def test_huge_reply_with_command_first_is_accepted():
    result = parse_reply("# Place ; on the stove &\n" + "x" * 1_000_000, HOLDING_POT)
    assert result.action == STOVE


def test_command_cut_by_the_scan_limit_is_rejected():
    reply = " " * (MAX_SCAN_CHARS - 20) + "# Place ; on the stove &"
    result = parse_reply(reply, HOLDING_POT)
    assert result.action is None
    assert "cut off" in result.reason


def test_command_after_the_scan_limit_is_not_seen():
    result = parse_reply("." * MAX_SCAN_CHARS + "# Place ; on the stove &", HOLDING_POT)
    assert result.action is None


def test_no_valid_actions_and_non_text_input():
    assert "no actions are available" in parse_reply("# Place ; on the stove &", ()).reason
    assert parse_reply(None, HOLDING_POT).action is None        # type: ignore[arg-type]
    assert parse_reply(b"# Place ; on the stove &", HOLDING_POT).action is None  # type: ignore[arg-type]


def test_returns_the_valid_list_member_itself():
    result = parse_reply("# place ; ON THE STOVE &", HOLDING_POT)
    assert any(result.action is member for member in HOLDING_POT)


# ------------------------------------------------------------------ fuzzing

SCENES = (EMPTY_HAND, HOLDING_POT,
          tuple(valid_actions(kitchen().with_holdings(robot="gallon of water", human="cutting board"))),
          (SemanticAction(Verb.MOVE, "on the stove"),))
ITEMS = sorted({a.item for actions in SCENES for a in actions}) + ["on the fridge", "stove", "pot", "", "#", ";"]
VERBS = [v.value for v in Verb] + ["Circular", "Pick up", "PLACE", "co carry", "grab", "Reasoning", "pour"]
QUOTES = ["", "'", '"', "\u2018", "\u2019", "\u201c", "`"]
NOISE = st.text(alphabet=st.sampled_from(list("#;&'\" \n\t.‘’“”abcdeonthstv-PlaceMove")), max_size=80)


# Strategies built once: building them inside a composite re-validates them on every draw.
_QUOTE = st.sampled_from(QUOTES)
_GAP = st.sampled_from(["", " ", "  "])
_SPACE = st.sampled_from(["", " "])
_VERB = st.sampled_from(VERBS)
_ITEM = st.sampled_from(ITEMS)
_END = st.sampled_from(["", " &", "&", " & more", "\n"])
_SCENE = st.sampled_from(SCENES)
_OP = st.sampled_from(["insert", "delete", "replace", "upper", "swap"])
_INDEX = st.integers(0, 10_000)
_CHAR = st.characters()
_SPECIAL = st.sampled_from(list("#;&' x\n\u2019"))
_OPS = st.integers(0, 6)


@st.composite
def composed(draw):
    q = draw(_QUOTE)
    return (draw(NOISE) + "#" + draw(_GAP) + draw(_VERB) + draw(_SPACE) + ";" + draw(_SPACE) + q
            + draw(_ITEM) + q + draw(_END) + draw(NOISE))


@st.composite
def mutated(draw):
    actions = draw(_SCENE)
    text = list(actions[draw(_INDEX) % len(actions)].reply)
    for _ in range(draw(_OPS)):
        op = draw(_OP)
        i = draw(_INDEX) % max(len(text), 1)
        if op == "insert":
            text.insert(i, draw(_CHAR))
        elif text and op == "delete":
            del text[i]
        elif text and op == "replace":
            text[i] = draw(_SPECIAL)
        elif text and op == "upper":
            text[i] = text[i].swapcase()
        elif len(text) > 1 and op == "swap":
            j = draw(_INDEX) % len(text)
            text[i], text[j] = text[j], text[i]
    return draw(NOISE) + "".join(text) + draw(NOISE)


REPLIES = st.one_of(st.text(max_size=200), NOISE, composed(), mutated())


@pytest.mark.slow
def test_fuzz_never_returns_an_invalid_action_and_never_raises():
    examples = []

    @settings(max_examples=10_000, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(actions=st.sampled_from(SCENES), reply=REPLIES)
    def check(actions, reply):
        result = parse_reply(reply, actions)  # an exception here fails the test
        examples.append(result.action is not None)
        assert result.action is None or result.action in actions
        assert isinstance(result.reason, str) and result.reason
        assert not result.reason.startswith("internal parse error"), result.reason

    check()
    assert len(examples) >= 10_000
    assert any(examples) and not all(examples)  # the mix reaches both acceptances and rejections
