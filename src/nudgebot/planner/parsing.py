"""Strict, tolerant parsing of planner replies: ``# Verb ; item &``.

A reply may carry reasoning before or after the command. The first command in
it counts (the paper: "One Command at a time"); it is accepted only when it
names one of the valid actions. Tolerated: any letter case, extra or missing
spaces around ``#``, ``;`` and ``&``, straight or curly quotes (or backticks)
around the item, a trailing full stop, and a missing final ``&`` when the
command ends the text (reported in the reason). Everything else is a rejection
whose reason says what was expected. :func:`parse_reply` never raises.
"""

from __future__ import annotations

import re
import unicodedata
from typing import NamedTuple, Sequence

from nudgebot.task.actions import SemanticAction, Verb

# Replies past this are degenerate (a model stuck repeating itself); scanning
# more costs time on the planner's path and finds nothing useful.
MAX_SCAN_CHARS = 20_000
# Reasons list valid actions; a scene with many objects must not make them huge.
MAX_LISTED_ACTIONS = 40
EXAMPLE = "# Place ; on the stove &"

# '#', a verb of one or two words, ';', the rest of the line.
_COMMAND = re.compile(r"#[ \t]*(?P<verb>[A-Za-z][A-Za-z_-]*(?:[ \t]+[A-Za-z][A-Za-z_-]*)?)[ \t]*;(?P<rest>[^\n\r]*)")
_QUOTES = "'\"`\u2018\u2019\u201a\u201b\u201c\u201d\u201e\u201f\u00ab\u00bb\u2039\u203a"
_VERB_ALIASES = {"pick up": Verb.PICK, "pickup": Verb.PICK, "put": Verb.PLACE, "put down": Verb.PLACE}


class ParseResult(NamedTuple):
    action: SemanticAction | None   # one of the valid actions, or None (rejected)
    reason: str                     # "ok", "ok (...)" or why the reply was rejected
    command: str | None = None      # the command text found, if any

    @property
    def ok(self) -> bool:
        return self.action is not None


def _norm(text: str) -> str:
    """Case-, width- and whitespace-insensitive form of a verb or item."""
    text = unicodedata.normalize("NFKC", text).casefold()
    return " ".join(text.split())


def _strip_item(raw: str) -> str:
    item = raw.strip()
    # Quotes and a trailing full stop, in any nesting ("'on the stove'." or `on the stove`).
    while item and (item[0] in _QUOTES or item[-1] in _QUOTES or item[-1] in ".,"):
        if item[0] in _QUOTES:
            item = item[1:]
        if item and (item[-1] in _QUOTES or item[-1] in ".,"):
            item = item[:-1]
        item = item.strip()
    return item


def _parse_verb(raw: str) -> Verb | None:
    key = _norm(raw)
    if key in _VERB_ALIASES:
        return _VERB_ALIASES[key]
    key = key.replace("_", "-").replace(" ", "-")
    for verb in Verb:
        if key == verb.value or key.replace("-", "") == verb.value.replace("-", ""):
            return verb
    return None


def _listed(actions: Sequence[SemanticAction]) -> str:
    shown = ", ".join(a.text for a in actions[:MAX_LISTED_ACTIONS])
    more = len(actions) - MAX_LISTED_ACTIONS
    return shown + (f", … ({more} more)" if more > 0 else "")


def _clip(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else text[:limit] + "…"


def parse_reply(text: str, valid_actions: Sequence[SemanticAction]) -> ParseResult:
    """Find the first ``# Verb ; item &`` in ``text`` and match it against ``valid_actions``.

    Returns the matching action from ``valid_actions`` (never any other) or None with a reason.
    """
    try:
        return _parse(text, tuple(valid_actions))
    except Exception as error:  # the planner's safety net: any surprise is a rejection, not a crash
        return ParseResult(None, f"internal parse error ({type(error).__name__}); expected a reply like {EXAMPLE}")


def _parse(text: str, valid: tuple[SemanticAction, ...]) -> ParseResult:
    if not isinstance(text, str):
        return ParseResult(None, f"expected the reply as text, got {type(text).__name__}")
    if not valid:
        return ParseResult(None, "no actions are available in this state; nothing can be chosen")
    expected = f"expected one command like {EXAMPLE} naming one of: {_listed(valid)}"
    if not text.strip():
        return ParseResult(None, f"empty reply; {expected}")
    scanned = text[:MAX_SCAN_CHARS]
    truncated = len(text) > MAX_SCAN_CHARS
    match = _COMMAND.search(scanned)
    if match is None:
        where = f"in the first {MAX_SCAN_CHARS} characters of a {len(text)}-character reply" if truncated else "in the reply"
        return ParseResult(None, f"no command found {where} (begin with '#', separate verb and item with ';', "
                                 f"end with '&'); {expected}")
    command = match.group(0)
    line_end = match.end()
    if truncated and line_end >= len(scanned):
        return ParseResult(None, f"the command is cut off at the {MAX_SCAN_CHARS}-character scan limit; {expected}",
                           _clip(command))
    rest = match.group("rest")
    notes: list[str] = []
    amp = rest.find("&")
    command_end = line_end
    if amp >= 0:
        raw_item = rest[:amp]
        command_end = match.start("rest") + amp + 1
        command = scanned[match.start():command_end]
    else:
        raw_item = rest
        if text[line_end:].strip():
            return ParseResult(None, f"the command {_clip(command)!r} does not end with '&'; {expected}",
                               _clip(command))
        notes.append("missing final '&'")
    others = len(_COMMAND.findall(scanned[command_end:]))
    if others:
        notes.append(f"ignored {others} further command(s): one command at a time")

    verb = _parse_verb(match.group("verb"))
    if verb is None:
        names = ", ".join(v.value for v in Verb)
        return ParseResult(None, f"unknown verb {match.group('verb').strip()!r}; expected one of: {names}",
                           _clip(command))
    item = _strip_item(raw_item)
    if not item:
        return ParseResult(None, f"no item after ';' in {_clip(command)!r}; {expected}", _clip(command))

    action = _match(verb, item, valid)
    if action is not None:
        return ParseResult(action, "ok" + (f" ({'; '.join(notes)})" if notes else ""), _clip(command, 200))
    on_item = [a for a in valid if _norm(a.item) == _norm(item) or _squash(a.item) == _squash(item)]
    if on_item:
        return ParseResult(None, f"{verb.value!r} is not available on '{on_item[0].item}'; the actions available "
                                 f"on it are: {_listed(on_item)}", _clip(command))
    items = ", ".join(f"'{name}'" for name in dict.fromkeys(a.item for a in valid))
    with_verb = [a for a in valid if a.verb is verb]
    verb_part = (f"{verb.value} is available on: {_listed(with_verb)}" if with_verb
                 else f"{verb.value} is not available now")
    return ParseResult(None, f"no available action on {_clip(item)!r}; expected one of the items {items} "
                             f"({verb_part})", _clip(command))


def _squash(text: str) -> str:
    return "".join(_norm(text).split())


def _match(verb: Verb, item: str, valid: tuple[SemanticAction, ...]) -> SemanticAction | None:
    key = _norm(item)
    for action in valid:
        if action.verb is verb and _norm(action.item) == key:
            return action
    # Missing spaces inside the item ("onthestove"): accept only an unambiguous match.
    squashed = _squash(item)
    candidates = [a for a in valid if a.verb is verb and _squash(a.item) == squashed]
    return candidates[0] if len(candidates) == 1 else None
