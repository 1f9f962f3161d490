"""Which tokens one llama.cpp batch evaluates to score choices after a prompt.

Pure planning, no llama.cpp: :mod:`nudgebot.planner.backends.local` fills a batch
from the rows made here and decodes it once, so the prompt's new tokens and the
choices cost one call (each call has a fixed cost: docs/performance.md).

The prompt is sequence 0; choice ``i`` is sequence ``1 + i``. The prompt's new
tokens belong to every sequence; past them the choices form a prefix tree whose
cells are shared by the choices with that prefix. Every sequence covers the
positions it sees exactly once and in increasing order, as llama.cpp requires.
(Two prompts with their trees in one batch do not give the same log-probabilities
as one prompt at a time with this llama.cpp: a prompt per batch.)
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from nudgebot.errors import NudgebotError


class Row(NamedTuple):
    token: int
    pos: int                    # position in the sequence(s)
    seq_ids: tuple[int, ...]    # the sequences this cell belongs to
    key: tuple[int, ...] | None  # the choice prefix whose next-token logits this row gives, or None


def decision_prefixes(seqs: Sequence[Sequence[int]]) -> list[list[int]]:
    """Each token sequence up to the token that tells it apart from all the others.

    Past that token a choice is forced (no other choice continues its prefix), so
    the model's probabilities there say nothing about which choice it prefers; not
    scoring them leaves out most item tokens of the batch. A sequence that is a
    prefix of another, or a duplicate, is kept whole.
    """
    order = sorted(range(len(seqs)), key=lambda i: list(seqs[i]))
    shared = [0] * len(seqs)    # longest prefix shared with any other: a sorted neighbour's
    for a, b in zip(order, order[1:]):
        common = _common_prefix(seqs[a], seqs[b])
        shared[a], shared[b] = max(shared[a], common), max(shared[b], common)
    return [list(seq[:shared[i] + 1]) if shared[i] < len(seq) else list(seq)
            for i, seq in enumerate(seqs)]


def _common_prefix(a: Sequence[int], b: Sequence[int]) -> int:
    n = 0
    for x, y in zip(a, b):
        if x != y:
            break
        n += 1
    return n


def choice_batch(prompt_len: int, tokens: Sequence[int], seqs: Sequence[Sequence[int]]) -> list[Row]:
    """The rows of one batch, each after the rows it attends to.

    prompt_len: tokens in the whole prompt; tokens: its last ``len(tokens)`` tokens, not
    yet in the KV cache (may be empty when the prompt's last token was evaluated
    before); seqs: the choices' tokens (non-empty). Row key ``prefix`` marks the row
    whose logits score the token after ``prefix``: ``log p(seqs[i][d] | prompt +
    seqs[i][:d])`` is row ``tuple(seqs[i][:d])``'s.
    """
    if not seqs or any(len(s) < 1 for s in seqs):
        raise NudgebotError("choice_batch: expected non-empty choices")
    start, last = prompt_len - len(tokens), len(tokens) - 1
    everyone = tuple(range(1 + len(seqs)))
    rows = [Row(t, start + j, everyone, () if j == last else None) for j, t in enumerate(tokens)]
    members: dict[tuple[int, ...], list[int]] = {}
    for i, seq in enumerate(seqs):
        for d in range(1, len(seq)):     # the last token of a choice needs no logits
            members.setdefault(tuple(seq[:d]), []).append(1 + i)
    base = prompt_len - 1  # position of the prompt's last token
    return rows + [Row(prefix[-1], base + len(prefix), tuple(ids), prefix) for prefix, ids in members.items()]
