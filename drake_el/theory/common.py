"""Small functions the theory modules have in common: plural words, lists of
followers, and a golden-section maximizer."""

import math
from collections.abc import Callable, Sequence


def plural(count: int, word: str) -> str:
    """``"1 follower"``, ``"3 followers"``.

    Args:
        count: How many.
        word: The noun, singular.

    Returns:
        The count and the noun.
    """
    return f"{count} {word}" if count == 1 else f"{count} {word}s"


def follower_list(followers: Sequence[int]) -> str:
    """``"1, 3"``.

    Args:
        followers: 1-based followers.

    Returns:
        Them, comma-separated.
    """
    return ", ".join(str(i) for i in followers)


def golden_max(fun: Callable[[float], float], lo: float, hi: float, iters: int = 80) -> float:
    """Maximizer of a unimodal scalar function on [lo, hi] (golden section).

    Args:
        fun: The function.
        lo: The interval's lower end.
        hi: The interval's upper end.
        iters: Golden-section steps.

    Returns:
        The maximizer's estimate.
    """
    r = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    x1, x2 = b - r * (b - a), a + r * (b - a)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iters):
        if f1 < f2:
            a, x1, f1 = x1, x2, f2
            x2 = a + r * (b - a)
            f2 = fun(x2)
        else:
            b, x2, f2 = x2, x1, f1
            x1 = b - r * (b - a)
            f1 = fun(x1)
    return 0.5 * (a + b)
