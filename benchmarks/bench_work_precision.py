"""Work-precision table of the integrators.

Run:  python benchmarks/bench_work_precision.py [--repeat 1] [--png work_precision.png]

The three cases of the report (``granfric.report.work_precision.report_cases``):
the fig:f5 smooth inertial oscillation (scaled final-state error) and the
fig:f2 stick-slip period (relative error), against DOP853 at rtol = 1e-13, and
the stiff fig:f8 stick-slip period (implicit methods), against Radau at 1e-12.
Prints the markdown table; with ``--png`` also writes the plot.
"""
from __future__ import annotations

import argparse
import os

from granfric.report.work_precision import format_table, plot_work_precision, report_cases, work_precision


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="wall time = best of this many runs")
    ap.add_argument("--png", default=None, help="also write the plot to this file")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rows = []
    for label, p, T, y0, meas, methods, reference in report_cases():
        rows += work_precision(p, T, y0=y0, measure=meas, case=label, repeat=a.repeat, methods=methods,
                               reference=reference)
    print(format_table(rows), end="")
    if a.png:
        print("wrote", plot_work_precision(rows, a.png))


if __name__ == "__main__":
    main()
