"""Every example script runs briefly."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_quickstart(capsys):
    assert load("quickstart").main(["--short"]) == 0
    assert "follower4" in capsys.readouterr().out


def test_trigger_study(tmp_path, capsys):
    assert load("trigger_study").main(["--short", "--output", str(tmp_path), "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "Zeno detection" in out  # the letter as written piles up at once
    assert (tmp_path / "compare.md").is_file() and (tmp_path / "compare.png").is_file()


@pytest.mark.parametrize("script", sorted(p.stem for p in EXAMPLES.glob("*.py")))
def test_every_example_has_main_and_short_flag(script):
    text = (EXAMPLES / f"{script}.py").read_text()
    assert "def main(" in text and "--short" in text
