"""Values written as text, for reports and messages: one number formatter
(:func:`number`), the one-line repr of a value (:func:`shown`) and the
Markdown tables of the reports (:func:`markdown_table`).

A neutral module: the standard library only (no NumPy, no pydrake, nothing
of drake_el), so that the math (laws.py, theory/), the systems and the
scenario all format alike without importing one another.
"""

import math
import reprlib

#: An integer with at least this many digits is written as its length
#: (its repr is unreadable; Python refuses to write one of more than 4300).
HUGE_INTEGER_DIGITS = 21


def shown(value) -> str:
    """``reprlib.repr(value)`` for a message (long values shortened), or a
    description where even that fails (an integer of more than 4300 digits:
    Python refuses to write it).

    Args:
        value: Any value.

    Returns:
        One line of text.
    """
    try:
        return " ".join(reprlib.repr(value).split())  # one line (numpy breaks rows)
    except ValueError:
        if isinstance(value, int):
            return "an integer of more than 4300 digits"
        return f"a {type(value).__name__} holding an integer of more than 4300 digits"


def _huge_integer(value) -> str | None:
    """ "an integer of K digits" for an int of HUGE_INTEGER_DIGITS digits or
    more (not a bool), else None."""
    if isinstance(value, int) and not isinstance(value, bool):
        if abs(value) >= 10 ** (HUGE_INTEGER_DIGITS - 1):
            try:
                return f"an integer of {len(str(abs(value)))} digits"
            except ValueError:
                return "an integer of more than 4300 digits"
    return None


def number(
    value,
    digits: int | None = 4,
    *,
    missing: str = "n/a",
    non_finite: str | None = "n/a",
    max_repr: int = 120,
) -> str:
    """A value as text: a number with ``digits`` significant digits, or
    (``digits`` None) the value's repr for a message.

    With ``digits`` (reports): None is ``missing``; a bool is ``True`` or
    ``False``; a list or tuple is ``[a, b, ...]``, each entry formatted
    alike; a nan or infinite number is ``non_finite`` (None: as Python
    writes it, ``nan``, ``inf``); an integer too large for a float is
    written as its length; any other real number as ``f"{x:.{digits}g}"``.

    Without ``digits`` (messages): the repr of ``value``, except that an
    integer of HUGE_INTEGER_DIGITS digits or more is written as its length,
    and a repr longer than ``max_repr`` characters is shortened by
    :func:`shown`.

    Args:
        value: The value to write.
        digits: Significant digits of a number, or None for a repr.
        missing: The text for None (with ``digits``).
        non_finite: The text for nan and infinities (with ``digits``), or
            None to write them as Python does.
        max_repr: The longest repr kept whole (without ``digits``).

    Returns:
        One line of text.
    """
    if digits is None:
        huge = _huge_integer(value)
        if huge is not None:
            return huge
        text = repr(value)
        return text if len(text) <= max_repr else shown(value)
    if value is None:
        return missing
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (list, tuple)):
        inner = ", ".join(number(v, digits, missing=missing, non_finite=non_finite) for v in value)
        return "[" + inner + "]"
    try:
        x = float(value)
    except OverflowError:
        return _huge_integer(value) or "an integer too large for a float"
    if not math.isfinite(x) and non_finite is not None:
        return non_finite
    return f"{x:.{digits}g}"


def markdown_cell(text: str) -> str:
    """Text for a Markdown table cell: a bare ``|`` would end the cell."""
    return text.replace("|", "\\|")


def markdown_table(header, rows) -> list[str]:
    """A Markdown table as lines: the header row, its ``|---|`` rule and
    one line per row, each cell written as ``str(cell)`` between ``| ``
    and `` |`` (an empty cell as ``| |``). The cells are taken as given:
    escape a ``|`` in a text first (:func:`markdown_cell`). Every report
    that writes a table (report.md, compare.md, study.md) writes it so.

    Args:
        header: The column titles.
        rows: The rows, each with one cell per column.

    Returns:
        The table's lines, without a blank line around them.

    Raises:
        ValueError: a row whose cells are not one per column.
    """
    header = [str(c) for c in header]

    def line(cells) -> str:
        return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|"

    lines = [line(header), "|" + "---|" * len(header)]
    for cells in rows:
        cells = [str(c) for c in cells]
        if len(cells) != len(header):
            raise ValueError(f"markdown_table: a row of {len(cells)} cells, {len(header)} columns")
        lines.append(line(cells))
    return lines
