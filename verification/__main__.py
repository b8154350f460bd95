"""`make verify`: the verification report over results folders.

    python3 -m verification [--results DIR ...] [--out DIR]

Collects every results folder below the given roots (default: results/), compares runs of the
same case by both engines, checks the paper's qualitative findings on the runs present, and writes
summary.csv, engine_pairs.csv, findings.csv, overview.png and report.md to --out
(default: results/verification)."""
import argparse
import sys

from .compare import find_result_folders
from .report import meshes_of, write_report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python3 -m verification", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", nargs="+", default=["results"], help="roots to search")
    parser.add_argument("--out", default="results/verification", help="report folder")
    args = parser.parse_args(argv)
    folders = [f for f in find_result_folders(args.results) if "verification" not in f]
    if not folders:
        print(f"verification: no results folders under {args.results}; run `make run` or "
              "`python3 -m lattice_ref run ...` first", file=sys.stderr)
        return 1
    report = write_report(args.out, folders, meshes_of(folders))
    print(report["table"].drop(columns=["folder"]).to_string(index=False))
    print()
    print(report["findings"].to_string(index=False))
    print(f"\nreport written to {args.out}/report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
