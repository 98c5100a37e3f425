"""The instruction as word ids. CLIP cannot be loaded offline here, so the network learns a word
table; with flowbench's 18 instructions this is close to a task id (docs/baseline.md)."""

from collections.abc import Iterable

import numpy as np

UNKNOWN = "<unk>"
MAX_WORDS = 6


def words(instruction: str) -> list[str]:
    return instruction.lower().split()


def vocabulary(instructions: Iterable[str]) -> list[str]:
    """Index 0 is the unknown word; the rest sorted, so the table does not depend on data order."""
    return [UNKNOWN] + sorted({w for text in instructions for w in words(text)})


def encode(instruction: str, vocab: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(MAX_WORDS,) int32 ids and (MAX_WORDS,) float32 mask of ``instruction``'s first words."""
    index = {w: i for i, w in enumerate(vocab)}
    ids = [index.get(w, 0) for w in words(instruction)][:MAX_WORDS]
    mask = np.zeros(MAX_WORDS, dtype=np.float32)
    mask[: len(ids)] = 1.0
    return np.array(ids + [0] * (MAX_WORDS - len(ids)), dtype=np.int32), mask
