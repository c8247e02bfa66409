"""The CPU time of the cohort's tolerance-rule counts (:func:`lineanalog.study.cohort.rule_counts`) for the first N
subjects of the Pulse Wave Database, as they are (the database's grid repeats subjects' inputs), with every
subject's inputs made distinct (k3 moved by 1e-12 per row: the cost when no subject can be shared), and with every
subject's heart rate made distinct too (moved by 1e-9 per row: each subject at its own highest harmonic, as in a
design sampled over the heart rate), and their counts.  ``--checkout DIR`` times another checkout's package (run
it in turns with this one, the same minutes).

    python benchmarks/cohort_rule_speed.py --subjects 1000 --repeats 5
    python benchmarks/cohort_rule_speed.py --checkout /tmp/base
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subjects", type=int, default=1000)
    parser.add_argument("--harmonics", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--checkout", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        help="the checkout whose package is timed (default this one)")
    args = parser.parse_args(argv)
    sys.path[:0] = [os.path.abspath(args.checkout)]
    import numpy as np

    import lineanalog
    from lineanalog.study import cohort as co

    print(f"package {os.path.dirname(lineanalog.__file__)}; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    table = co.read_subjects().rows(slice(0, args.subjects))
    distinct = co.Subjects({k: v.copy() for k, v in table.table.items()}, table.source)
    distinct.table["k3"] = distinct.table["k3"] * (1 + 1e-12 * np.arange(distinct.n))
    rates = co.Subjects({k: v.copy() for k, v in distinct.table.items()}, table.source)
    rates.table["hr"] = rates.table["hr"] * (1 + 1e-9 * np.arange(rates.n))
    for name, subjects in (("as in the database", table), ("every subject distinct", distinct),
                           ("every heart rate distinct too", rates)):
        cohort = co.generate(subjects)
        counts = co.rule_counts(cohort, args.harmonics)  # (and the caches warm)
        times = []
        for _ in range(args.repeats):
            c0 = time.process_time()
            co.rule_counts(cohort, args.harmonics)
            times.append(time.process_time() - c0)
        print(f"{cohort.n} subjects, {name}: {int(np.sum(counts))} cells; CPU "
              f"{' '.join(f'{t:.3f}' for t in sorted(times))} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
