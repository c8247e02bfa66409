"""List test lines with a numerical tolerance but no derivation beside it (a heuristic for issue 21's audit).

A line counts when it holds ``rtol=``, ``atol=``, ``rel=``, ``abs=``, ``approx(``, ``< 1e-`` or ``<= 1e-`` and
neither it nor the line before it (nor the line before a continuation) has a comment.  ``--literal`` keeps only
lines whose tolerance is a bare number (``1e-12``), not one computed from EPS, a count or a bound.

    python tools/undocumented_tolerances.py [--literal] [paths ...]   (default: tests/)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

TOLERANCE = re.compile(r"rtol=|atol=|\brel=|\babs=|approx\(|<=? *1e-|<=? *\d+(\.\d+)?e-\d")
LITERAL = re.compile(r"(rtol|atol|rel|abs)=(\d+(\.\d+)?e-\d+|0\.\d+)\b"  # a bare number as the tolerance,
                     r"|approx\([^,()]*(\([^()]*\))?[^,()]*\)"          # approx's default one,
                     r"|<=? *\d+(\.\d+)?e-\d")                           # or a literal bound


def undocumented(path: Path, literal: bool):
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        code = line.split("#", 1)[0]
        if not TOLERANCE.search(code) or "#" in line:
            continue
        if literal and not LITERAL.search(code):
            continue
        before = [lines[j].strip() for j in range(max(0, i - 2), i)]
        if any(b.startswith("#") for b in before) or (before and "#" in before[-1]):
            continue
        yield i + 1, line.strip()


def main(argv):
    literal = "--literal" in argv
    paths = [Path(a) for a in argv if not a.startswith("--")] or [Path("tests")]
    files = sorted(f for p in paths for f in (p.rglob("test_*.py") if p.is_dir() else [p]))
    count = 0
    for file in files:
        for number, text in undocumented(file, literal):
            print(f"{file}:{number}: {text}")
            count += 1
    print(f"{count} lines", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])
