"""The triggering study of the letter's scenario: the trigger as written, its
Zeno-free variants and baselines (drake-el compare), into results/trigger_study.

    python examples/trigger_study.py              # 100 s per variant (several minutes)
    python examples/trigger_study.py --short      # 0.02 s per variant (what the tests run)
"""

import argparse
from pathlib import Path

from drake_el.cli import job_count, positive_time
from drake_el.compare import compare
from drake_el.scenario import load_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--short", action="store_true", help="0.02 s per variant")
    parser.add_argument("--t-final", type=positive_time, default=None)
    parser.add_argument("--output", type=Path, default=Path("results/trigger_study"))
    parser.add_argument("--jobs", type=job_count, default=None)
    args = parser.parse_args(argv)
    t_final = 0.02 if args.short else args.t_final
    data = compare(args.output, load_scenario(), t_final=t_final, jobs=args.jobs)
    print((args.output / "compare.md").read_text())
    for row in data["variants"]:
        print(f"{row['label']}: {row['ended']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
