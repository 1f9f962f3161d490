"""The batch plan of the local backend's scoring: prefix trees per prompt, llama.cpp's sequence rules."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.choice_batch import choice_batch, decision_prefixes

_SEQS = st.lists(st.lists(st.integers(0, 4), min_size=1, max_size=6), min_size=2, max_size=12, unique_by=tuple)
_TOKENS = st.lists(st.integers(100, 200), min_size=1, max_size=8)


@given(_SEQS)
def test_decision_prefixes_are_the_shortest_that_tell_each_sequence_apart(seqs):
    prefixes = decision_prefixes(seqs)
    for i, (seq, prefix) in enumerate(zip(seqs, prefixes)):
        others = [s for j, s in enumerate(seqs) if j != i]
        assert seq[:len(prefix)] == prefix
        if any(other[:len(seq)] == seq for other in others):   # a prefix of another: kept whole
            assert prefix == seq
            continue
        assert not any(other[:len(prefix)] == prefix for other in others)     # tells it apart
        assert any(other[:len(prefix) - 1] == prefix[:-1] for other in others)  # and is shortest


@given(st.integers(1, 50), _TOKENS, st.booleans(), _SEQS)
def test_every_sequence_sees_its_tokens_once_in_order(cached, tokens, prompt_cached, seqs):
    tokens = [] if prompt_cached else tokens   # [] : the prompt's last token was evaluated before
    prompt_len = cached + len(tokens)
    rows = choice_batch(prompt_len, tokens, seqs)
    start = prompt_len - len(tokens)
    for seq_id in range(1 + len(seqs)):
        mine = [row for row in rows if seq_id in row.seq_ids]
        # consecutive after the cached cells, in batch order (llama.cpp's rule for a sequence)
        assert [row.pos for row in mine] == list(range(start, start + len(mine)))
        expected = list(tokens) + (list(seqs[seq_id - 1][:-1]) if seq_id else [])  # a choice's last needs no logits
        assert [row.token for row in mine] == expected


@given(_TOKENS, _SEQS)
def test_each_scored_token_reads_the_logits_of_the_row_before_it(tokens, seqs):
    rows = choice_batch(10 + len(tokens), tokens, seqs)
    keys = [row.key for row in rows if row.key is not None]
    assert len(keys) == len(set(keys)) and () in keys
    index = {row.key: k for k, row in enumerate(rows) if row.key is not None}
    for seq in seqs:
        for d in range(len(seq)):
            row = rows[index[tuple(seq[:d])]]
            # the predicting row is the prompt's last token (d = 0) or the choice's token d − 1, just before
            assert row.token == (tokens[-1] if d == 0 else seq[d - 1])
            assert row.pos == 10 + len(tokens) - 1 + d


def test_empty_choices_are_refused():
    with pytest.raises(NudgebotError, match="non-empty"):
        choice_batch(3, [1], [])
    with pytest.raises(NudgebotError, match="non-empty"):
        choice_batch(3, [1], [[2], []])
