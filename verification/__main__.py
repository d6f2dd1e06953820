"""Command line: ``python -m verification {verify,study,bench} [options]``."""
from __future__ import annotations

import argparse
import sys


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd = argv.pop(0) if argv else "verify"
    if cmd == "study":
        from .study import main as study_main
        return study_main(argv)
    if cmd == "bench":
        from .bench import main as bench_main
        return bench_main(argv)
    if cmd == "verify":
        from .suite import CASES, run_suite
        ap = argparse.ArgumentParser(prog="python -m verification verify",
                                     description="Run the verification cases and regenerate reports/.")
        ap.add_argument("--quick", action="store_true", help="coarse smoke run of every case")
        ap.add_argument("--case", action="append", choices=list(CASES), help="run only this case (repeatable)")
        ap.add_argument("--out", default=None, help="output directory (default: reports/)")
        ap.add_argument("--ablation", action="store_true",
                        help="also run the dike and dam-break cases with 'shepard' alone and 'gradient' alone")
        a = ap.parse_args(argv)
        run_suite(a.case, quick=a.quick, out_dir=a.out, ablation=a.ablation)
        return 0
    print(f"unknown command {cmd!r}; use 'verify', 'study' or 'bench'", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
