"""Compare the figures a document quotes with the figures the code prints, as numbers.

A document quotes a run: its words must be the code's words, and its numbers the code's numbers
*to the precision the method has*, never to the last printed digit. Two machines (another CPU,
another BLAS kernel) round differently, and an iterative solver then stops a few ulps elsewhere,
so ``58.736`` on one machine is ``58.735`` on another. A printed number stands for the interval
of half a unit of its last digit about it; two printed numbers agree when those intervals,
widened by the method's tolerance ``atol + rtol * |x|``, overlap.

A count of draws (``286 of 300``, ``93%`` of 120 draws) is compared to within one draw, or its
binomial sampling error if that is larger: a draw that falls within rounding of a threshold may
fall on the other side on another machine, and the count is never quoted more precisely than its
own sampling error anyway (:func:`count_tolerance`).

Words (everything that is not a number) must agree exactly.
"""

from __future__ import annotations

import re

__all__ = [
    "NUMBER",
    "numbers",
    "words",
    "count_tolerance",
    "figures_agree",
    "assert_figures_agree",
    "docs_block",
    "find_quoted",
]

#: A number as printed: optional sign, digits, optional decimals, optional exponent; not part of a
#: name (``S1``, ``bushing_B``, ``chi2``) nor of a longer run of digits and dots (a version ``2.0.1``).
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?(?![\w.]*\d)")


def _half_unit(token: str) -> float:
    """Half a unit of the last printed digit of ``token``: ``58.736`` -> 5e-4, ``3.7e-13`` -> 5e-15."""
    mantissa, _, exponent = token.lower().lstrip("+-").partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def numbers(text: str) -> list[tuple[float, float]]:
    """The numbers of ``text`` in order, each as ``(value, half a unit of its last digit)``."""
    return [(float(m.group()), _half_unit(m.group())) for m in NUMBER.finditer(text)]


def words(text: str) -> list[str]:
    """``text`` with every number replaced by ``#``, split on white space."""
    return NUMBER.sub("#", text).split()


def count_tolerance(count: float, n: int) -> float:
    """How far a count of ``count`` successes in ``n`` draws may be quoted from another machine's:
    one draw, or its binomial standard deviation ``sqrt(n p (1 - p))`` if larger."""
    p = min(max(count / n, 0.0), 1.0)
    return max(1.0, (n * p * (1.0 - p)) ** 0.5)


_PERCENT = re.compile(NUMBER.pattern + r"(?=%)")


def figures_agree(
    shown: str, printed: str, *, rtol: float, atol: float = 0.0, percent_of: int | None = None
) -> bool:
    """Do ``shown`` and ``printed`` say the same words, with numbers equal within the tolerance?

    Parameters
    ----------
    shown, printed : str
        A line or a sentence as the document has it, and as the code prints it now.
    rtol, atol : float
        The method's tolerance on a figure: ``atol + rtol * |x|`` (in the figure's unit), on top of
        the half units of both printed values.
    percent_of : int, optional
        A number followed by ``%`` is a share of this many draws: compared within
        :func:`count_tolerance` (give the smallest group the text quotes a share of).
    """
    if words(shown) != words(printed):
        return False
    percents = {m.start() for m in _PERCENT.finditer(printed)} if percent_of else set()
    starts = [m.start() for m in NUMBER.finditer(printed)]
    for (a, ha), (b, hb), at in zip(numbers(shown), numbers(printed), starts, strict=True):
        if at in percents:
            assert percent_of is not None
            allowed = 100.0 * count_tolerance(b * percent_of / 100.0, percent_of) / percent_of
        else:
            allowed = atol + rtol * max(abs(a), abs(b))
        if abs(a - b) > ha + hb + allowed:
            return False
    return True


def assert_figures_agree(
    shown: list[str], printed: list[str], *, rtol: float, atol: float = 0.0, percent_of: int | None = None
) -> None:
    """Every line of ``shown`` agrees with the line of ``printed`` at the same place."""
    assert len(shown) == len(printed), (len(shown), len(printed))
    for a, b in zip(shown, printed, strict=True):
        agree = figures_agree(a, b, rtol=rtol, atol=atol, percent_of=percent_of)
        assert agree, f"\nshown:   {a}\nprinted: {b}"


def docs_block(text: str, marker: str = "") -> list[str]:
    """The lines of the first ```` ```text ```` block after ``marker`` (the document's first block
    without one) in a document's ``text``, trailing blank lines dropped."""
    after = text.split(marker, 1)[1] if marker else text
    block = after.split("```text\n", 1)[1].split("```", 1)[0]
    return block.rstrip("\n").splitlines()


def find_quoted(
    printed: str, document: str, *, rtol: float, atol: float = 0.0, percent_of: int | None = None
) -> str:
    """The passage of ``document`` (white space folded) that quotes ``printed``, else AssertionError.

    The passage has ``printed``'s words, and numbers that agree with its numbers within the
    tolerance (see :func:`figures_agree`).
    """
    text = " ".join(document.split())
    pattern = r"\s+".join(
        NUMBER.pattern if word == "#" else re.escape(word).replace("\\#", NUMBER.pattern)
        for word in words(printed)
    )
    candidates = [m.group() for m in re.finditer(pattern, text)]
    for candidate in candidates:
        if figures_agree(candidate, printed, rtol=rtol, atol=atol, percent_of=percent_of):
            return candidate
    raise AssertionError(f"not quoted: {printed!r}; passages with its words: {candidates!r}")
