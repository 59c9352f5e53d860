"""The README's Python example runs as written."""

import re
from pathlib import Path

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def test_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks, "README has no Python example"
    exec(compile(blocks[0], "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("digraph"), out[0]  # the Graphviz export
    complete, counts = out[-1].split(" ", 1)
    assert complete == "True"  # result.complete
    counts = [int(c) for c in counts.strip("[]").split(",")]
    # 2 s of periodic checks every 1 ms: four followers, each with events,
    # at most one per check
    assert len(counts) == 4 and all(0 < c <= 2000 for c in counts), counts


def two_commands_section() -> str:
    return README.split("## Two commands", 1)[1].split("\n## ", 1)[0]


def test_two_commands_are_two_commands():
    blocks = re.findall(r"```bash\n(.*?)```", two_commands_section(), flags=re.S)
    assert [len(b.splitlines()) for b in blocks] == [1, 1], blocks
    main_job, tests = (b.strip() for b in blocks)
    assert main_job.startswith("python3 -m venv .venv && .venv/bin/pip install -e . && ")
    assert main_job.endswith(".venv/bin/drake-el reproduce --output results/letter")
    assert tests.startswith('python3 -m venv .venv && .venv/bin/pip install -e ".[test]" && ')
    assert tests.endswith(".venv/bin/python -m pytest -q -n auto --dist loadfile")
    # The CI marker is a comment on the second command, not a command of its own.
    assert README.count("<!-- ci:") == 1
    assert re.search(r"<!-- ci:test [^\n]*-->\n```bash\n" + re.escape(tests) + "\n```", README)


def test_ci_runs_the_readmes_test_command(tmp_path):
    import os
    import subprocess

    root = Path(__file__).resolve().parent.parent
    tests = re.findall(r"```bash\n(.*?)```", two_commands_section(), flags=re.S)[1].strip()
    env = {k: v for k, v in os.environ.items() if k != "CI_VENV"}

    def printed(**extra):
        proc = subprocess.run(
            ["bash", str(root / ".ci" / "run"), "--print"],
            capture_output=True,
            text=True,
            env={**env, **extra},
            timeout=60,
        )
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr
        return proc.stdout.strip()

    assert printed() == tests
    venv = tmp_path / "ci venv"
    quoted = str(venv).replace(" ", "\\ ")
    assert printed(CI_VENV=str(venv)) == tests.replace(".venv", quoted)
    assert list(tmp_path.iterdir()) == []  # --print runs nothing


def test_readme_is_short_and_for_users():
    assert len(README.splitlines()) <= 200
    lower = README.lower()
    # Words about how the project is made, spelled backwards so that this
    # file does not hold them itself.
    for backwards in ("noisses", "dm.seton", "derahs/..", "maet eht", "repleh", "# eussi"):
        word = backwards[::-1]
        assert word not in lower, word


def test_the_layout_names_modules_that_exist_and_where_eq_10_is():
    layout = README.split("## Layout", 1)[1].split("```")[1]
    root = Path(__file__).resolve().parent.parent
    named = []
    for line in layout.splitlines():
        first = line.split()[0] if line.split() else ""
        top = first if line == line.lstrip() and first.endswith("/") else "drake_el/"
        named += [root / top / name for name in re.findall(r"[\w/]+\.py", line)]
    assert len(named) > 20, named
    for path in named:
        assert path.is_file(), path
    # A newcomer looks for the trigger function of eq. (10) here.
    from drake_el import laws

    assert "eq. (10) = laws.trigger_function" in layout
    assert "eq. (10)" in laws.trigger_function.__doc__
