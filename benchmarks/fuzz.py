"""The long fuzz run: every target of tests/test_fuzz.py with many more
generated inputs than CI's fixed sample, from a printed seed.

    python benchmarks/fuzz.py                    # 2,000 inputs per target, a random seed
    python benchmarks/fuzz.py --examples 200 --seed 7

It prints, per target, how many inputs were taken, refused or ran, and
whether any input broke the promise (an exception other than a one-line
refusal, an exit code 4, a crash would end this process). One JSON line at
the end; docs/robustness.md shows the latest run.
"""

import argparse
import contextlib
import io
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


class _Capture:
    """capsys for a direct call: captures stdout and stderr of each example."""

    def __init__(self):
        self._out, self._err = io.StringIO(), io.StringIO()
        self._stack = contextlib.ExitStack()
        self._stack.enter_context(contextlib.redirect_stdout(self._out))
        self._stack.enter_context(contextlib.redirect_stderr(self._err))

    def readouterr(self):
        out, err = self._out.getvalue(), self._err.getvalue()
        self._out.seek(0), self._out.truncate(), self._err.seek(0), self._err.truncate()
        return type("Captured", (), {"out": out, "err": err})()

    def close(self):
        self._stack.close()


class _TmpFactory:
    def __init__(self, root: Path):
        self.root, self.count = root, 0

    def mktemp(self, name: str) -> Path:
        self.count += 1
        path = self.root / f"{name}{self.count}"
        path.mkdir()
        return path


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--examples", type=int, default=2000, help="inputs per target")
    p.add_argument("--seed", type=int, default=None, help="default: a random seed (printed)")
    args = p.parse_args(argv)
    seed = random.randrange(2**32) if args.seed is None else args.seed
    os.environ["FUZZ_EXAMPLES"] = str(args.examples)
    os.environ["FUZZ_SEED"] = str(seed)
    os.environ.setdefault("MPLBACKEND", "Agg")
    print(f"fuzz: {args.examples} inputs per target, seed {seed}", flush=True)
    sys.path.insert(0, str(ROOT / "tests"))
    import hypothesis
    from support import load_module

    from drake_el.scenario import load_scenario

    fuzz = load_module(ROOT / "tests" / "test_fuzz.py", "fuzz_targets")
    letter = load_scenario()
    targets = {
        "scenario": (fuzz.test_a_scenario_document_loads_and_runs_or_is_refused_in_one_line, {}),
        "study": (fuzz.test_a_study_file_gives_its_cases_or_is_refused_in_one_line, {}),
        "replace": (
            fuzz.test_replace_returns_a_valid_scenario_or_refuses_in_one_line,
            {"letter": letter},
        ),
        "systems": (
            fuzz.test_leaf_system_constructors_refuse_bad_arguments_in_one_line,
            {"letter": letter},
        ),
        "cli": (fuzz.test_command_line_flags_run_or_exit_2_in_one_line, {}),
        "folders": (fuzz.test_starting_a_run_removes_only_files_drake_el_writes, {}),
    }
    failures = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for name, (test, kwargs) in targets.items():
            capture = None
            if name == "cli":
                capture = _Capture()
                kwargs = {"capsys": capture, "tmp_path_factory": _TmpFactory(Path(tmp))}
            if name == "folders":
                kwargs = {"tmp_path_factory": _TmpFactory(Path(tmp))}
            try:
                hypothesis.seed(seed)(test)(**kwargs)
            except Exception as e:  # a broken promise: hypothesis shrank it to this
                failures[name] = f"{type(e).__name__}: {' '.join(str(e).split())[:500]}"
            finally:
                if capture is not None:
                    capture.close()
            seen = dict(fuzz.OUTCOMES.get(name, {}))
            print(
                f"  {name}: {seen}" + (f"  FAILED: {failures[name]}" if name in failures else ""),
                flush=True,
            )
    row = {
        "date": time.strftime("%Y-%m-%d"),
        "seed": seed,
        "examples_per_target": args.examples,
        "inputs": sum(sum(c.values()) for c in fuzz.OUTCOMES.values()),
        "outcomes": {k: dict(v) for k, v in fuzz.OUTCOMES.items()},
        "failures": failures,
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(row))
    return row


if __name__ == "__main__":
    sys.exit(1 if main()["failures"] else 0)
