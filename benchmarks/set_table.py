"""A published set's certificates as a Markdown table, one row an instance, beside the
best known values its instances record.

    python benchmarks/set_table.py oplib-v2 [--split 150]

For every instance of ``instances/SET`` (smallest n first): n, the certificate's
objective and bound, its certified gap ``(bound - objective) / bound``, whether it is
proved, and, where the instance's ``meta`` records one (``oplib-v2``: EA4OP's score),
the best known value and how far the certificate's path is from it.  Then per size
group (n up to ``--split`` and above): the count proved, the median and largest
certified gap, and how many certificates are at or above the best known.  Every
bound is checked not to be below the best known value (the script stops if one is).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

from figop_opt.instance_set import MANIFEST, SOLUTIONS

INSTANCES = Path(__file__).resolve().parents[1] / "instances"


def _rows(folder: Path) -> list[dict[str, Any]]:
    entries = json.loads((folder / MANIFEST).read_text())["instances"]
    certs = json.loads((folder / SOLUTIONS).read_text())
    rows = []
    for e in entries:
        c = certs[e["file"]]
        known = e["meta"].get("best_known")
        if known is not None and c["bound"] < known - 1e-9 * max(1.0, abs(known)):
            sys.exit(f"{e['file']}: the bound {c['bound']} is below the best known {known}")
        rows.append({"name": e["file"].removesuffix(".json"), "n": e["n"], "known": known, **c})
    rows.sort(key=lambda r: (r["n"], r["name"]))
    return rows


def _line(r: dict[str, Any]) -> str:
    known = r["known"]
    versus = "" if known is None else f"{known:g} | {100 * (r['objective'] - known) / known:+.2f} %"
    return (
        f"| {r['name']} | {r['n']} | {r['objective']:g} | {r['bound']:.1f} "
        f"| {100 * r['gap']:.2f} % | {'yes' if r['proved'] else 'no'} | {versus} |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("set", help="a folder of instances/, e.g. oplib-v2")
    ap.add_argument("--split", type=int, default=150, help="the largest n of the first group")
    args = ap.parse_args(argv)
    rows = _rows(INSTANCES / args.set)
    print(
        "| instance | n | objective | bound | certified gap | proved | best known | ours - best |"
    )
    print("|---|---:|---:|---:|---:|---|---:|---:|")
    for r in rows:
        print(_line(r))
    print()
    for lo, hi in ((0, args.split), (args.split + 1, max(r["n"] for r in rows))):
        group = [r for r in rows if lo <= r["n"] <= hi]
        if not group:
            continue
        gaps = [100 * r["gap"] for r in group]
        known = [r for r in group if r["known"] is not None]
        at_least = sum(r["objective"] >= r["known"] - 1e-9 for r in known)
        print(
            f"- n = {min(r['n'] for r in group)}-{hi} ({len(group)}): "
            f"{sum(r['proved'] for r in group)} proved; certified gap median "
            f"{statistics.median(gaps):.2f} %, largest {max(gaps):.2f} %"
            + (f"; {at_least} of {len(known)} at or above the best known" if known else "")
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
