"""Print one markdown table from several ``uprightnet evaluate`` output folders.

Run: ``python scripts/results_table.py eval/main/* [--label main]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uprightnet.evaluation.run import error_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("folders", nargs="+")
    args = parser.parse_args()
    rows: list[str] = []
    for folder in args.folders:
        metrics = json.loads((Path(folder) / "metrics.json").read_text())
        table = error_table(metrics).splitlines()
        rows += table[2:] if rows else table
    print("\n".join(rows))


if __name__ == "__main__":
    main()
