"""drake_el.text: the one number formatter, the one-line repr and the Markdown tables."""

import math

import numpy as np
import pytest

from drake_el.text import markdown_cell, markdown_table, number, shown


@pytest.mark.parametrize(
    "value, digits, expected",
    [
        (None, 4, "n/a"),
        (float("nan"), 4, "n/a"),
        (float("inf"), 4, "n/a"),
        (np.float32("nan"), 4, "n/a"),
        (1.23456789, 4, "1.235"),
        (1.23456789, 2, "1.2"),
        (np.float64(0.000123456), 3, "0.000123"),
        (5, 4, "5"),
        (123456, 4, "1.235e+05"),
        (True, 4, "True"),
        ([1.0, 2.5, None], 4, "[1, 2.5, n/a]"),
        ((0.5, [1.25, 3]), 2, "[0.5, [1.2, 3]]"),
        (10**400, 4, "an integer of 401 digits"),
    ],
)
def test_number_with_digits(value, digits, expected):
    assert number(value, digits) == expected


def test_number_can_write_non_finite_values_as_python_does():
    assert number(math.nan, non_finite=None) == "nan"
    assert number(-math.inf, non_finite=None) == "-inf"
    assert number(None, missing="-") == "-"


@pytest.mark.parametrize(
    "value, expected",
    [
        (None, "None"),
        ("abc", "'abc'"),
        (3, "3"),
        (10**19, "10000000000000000000"),
        (10**20, "an integer of 21 digits"),
        (-(10**30), "an integer of 31 digits"),
        (list(range(100)), shown(list(range(100)))),
    ],
)
def test_number_without_digits_is_a_repr_for_messages(value, expected):
    assert number(value, None) == expected


def test_an_integer_python_refuses_to_write_is_described():
    assert number(10**5000, None) == "an integer of more than 4300 digits"
    assert number(10**5000) == "an integer of more than 4300 digits"


def test_shown_is_one_line():
    assert "\n" not in shown(np.eye(3))
    assert shown([10**5000]) == "a list holding an integer of more than 4300 digits"


@pytest.mark.parametrize(
    "header, rows, expected",
    [
        (("a", "b"), [], ["| a | b |", "|---|---|"]),
        (("a", "b"), [(1, [2, 3])], ["| a | b |", "|---|---|", "| 1 | [2, 3] |"]),
        # an empty cell is "| |", as study.md's last row of a long study
        (("a", "b", "c"), [("...", "", "")], ["| a | b | c |", "|---|---|---|", "| ... | | |"]),
        (("x",), [(False,), (0,)], ["| x |", "|---|", "| False |", "| 0 |"]),
    ],
)
def test_markdown_table(header, rows, expected):
    assert markdown_table(header, rows) == expected


def test_markdown_table_refuses_a_row_of_another_width():
    with pytest.raises(ValueError, match="a row of 1 cells, 2 columns"):
        markdown_table(("a", "b"), [("only",)])


def test_markdown_cell_escapes_the_bar():
    assert markdown_cell("|q_i - q_0|") == "\\|q_i - q_0\\|"
