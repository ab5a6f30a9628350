"""Random damage to a document, for the parsers' fuzz tests: each edit overwrites a byte, cuts a run of
bytes or inserts one of the given tokens."""
from __future__ import annotations

import random


def mutate(rng: random.Random, data: bytes, edits: int, longest_cut: int, tokens: list[bytes]) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, edits)):
        pos = rng.randrange(len(out))
        op = rng.random()
        if op < 0.4:
            out[pos] = rng.randrange(256)
        elif op < 0.7:
            del out[pos:pos + rng.randint(1, longest_cut)]
        else:
            out[pos:pos] = rng.choice(tokens)
    return bytes(out)
