#!/usr/bin/env python3
"""Build notebooks/work_precision.ipynb (run: python notebooks/_build_work_precision_notebook.py).

The notebook is generated so that its source is reviewable here; it is executed
by the tests (tests/report/test_notebooks.py) and by the report.  It is committed
without outputs.  Budget: well under a minute of execution on a loaded machine
(the report's three cases with rtol down to 1e-8 and the dry stick-slip case over 8 s).
"""
from pathlib import Path

import nbformat as nbf

md, code = nbf.v4.new_markdown_cell, nbf.v4.new_code_cell

cells = [
    md("# Work-precision: what accuracy costs in time\n\n"
       "`granfric.simulate` offers the paper's fixed-step RK4 (compiled with numba, stick events located "
       "inside the step), the compiled adaptive `dp8` (Dormand-Prince 8(5,3)) and `rodas4` (Rosenbrock, "
       "stiff), and scipy's adaptive explicit (`rk45`, `dop853`) and implicit (`radau`, `bdf`) "
       "methods. `granfric.report.work_precision.work_precision` runs each method at several tolerances "
       "(RK4: several steps) and measures the error against a DOP853 run at `rtol = 1e-13` (the stiff case: "
       "scipy Radau at `rtol = 1e-12`):\n\n"
       "* **smooth** case (the `fig:f5` parameters, V = 50 mm/s, from the fixed point with z shifted by "
       "-0.1 um): a growing inertial oscillation with v > 0 throughout, no stick event; error = scaled error "
       "of the final state;\n"
       "* **non-smooth** case (the `fig:f2` stick-slip cycle of the dry set, from rest): error = relative "
       "error of the stick-slip period;\n"
       "* **stiff** case (the `fig:f8` wet stick-slip cycle with the 10 g slider, from rest, 3000 s): the "
       "relative error of its period, by the implicit methods.\n\n"
       "Work is counted two ways: evaluations of the right-hand side (what the method costs) and wall time "
       "(what the user waits; RK4, dp8 and rodas4 run as compiled loops, the scipy methods step in Python). "
       "To stay fast, this notebook stops the adaptive tolerances at 1e-8 and runs the stick-slip case over "
       "8 s (about four cycles) instead of the report's 12 s; `make demo` writes the full table to "
       "`report/work_precision.md`."),
    code("import time\n_t_start = time.perf_counter()\n"
         "import tempfile\nfrom pathlib import Path\n"
         "import numpy as np\n"
         "from IPython.display import Image, display\n"
         "from granfric.report.plots import figure_bytes, pyplot\n"
         "from granfric.report.work_precision import (ERROR_FLOOR, format_table, plot_work_precision,\n"
         "                                            report_cases, work_precision)"),
    md("## 1. The data\n\nOne row per run: method, rtol (or the RK4 step), error, right-hand-side evaluations, "
       "wall time."),
    code("rows = []\n"
         "for label, params, t_end, y0, measure, methods, reference in report_cases():\n"
         "    if label.startswith('non-smooth'):\n"
         "        t_end = 8.0  # shortened from the report's 12 s\n"
         "    case = label.split(',')[0] + f', {t_end:g} s'\n"
         "    rows += work_precision(params, t_end, y0=y0, measure=measure, tolerances=(1e-4, 1e-6, 1e-8),\n"
         "                           case=case, methods=methods, reference=reference)\n"
         "CASES = list(dict.fromkeys(r['case'] for r in rows))\n"
         "METHODS = list(dict.fromkeys(r['method'] for r in rows))\n"
         "print(format_table(rows))"),
    md("## 2. Work-precision diagrams\n\n"
       "Error against wall time (left) and against right-hand-side evaluations (right), one row per case. "
       "Lower left is better. The dashed line is the accuracy of the reference run: errors below it "
       "are not meaningful."),
    code("with tempfile.TemporaryDirectory() as tmp:\n"
         "    png = plot_work_precision(rows, Path(tmp) / 'work_precision.png')\n"
         "    display(Image(png.read_bytes()))"),
    md("## 3. Order from the slope\n\n"
       "For RK4 at a fixed step $h$ the global error should scale as $h^4$: the slope of $\\log$ error against "
       "$\\log h$ is the order. For every method, the slope of $\\log$ error against $\\log$ (evaluations), "
       "with the sign changed, is its *effective* order $p$ (error $\\propto N^{-p}$ for $N$ evaluations), "
       "meaningful only where the work actually grows with the accuracy asked for. An effective order far "
       "above the method's formal order means that over this short range the steps are still set partly by "
       "stability, so more work buys more accuracy than the asymptotic rate: it is not the order of the "
       "method. Points at the reference floor are left out of the fits."),
    code("FORMAL_ORDER = {'rk4': '4', 'dp8': '8', 'rodas4': '4', 'rk45': '5', 'dop853': '8', 'radau': '5',\n"
         "                'bdf': '1 to 5 (variable)'}\n\n\n"
         "def slope(x, y):\n"
         "    \"\"\"Least-squares slope of log y against log x.\"\"\"\n"
         "    return float(np.polyfit(np.log(x), np.log(y), 1)[0])\n\n\n"
         "def usable(case, method):\n"
         "    return [r for r in rows if r['case'] == case and r['method'] == method and r['error'] > ERROR_FLOOR]\n\n\n"
         "orders = {}\n"
         "for case in CASES:\n"
         "    print(case)\n"
         "    rk = usable(case, 'rk4')\n"
         "    if len(rk) >= 2:  # the stiff case runs the implicit methods only\n"
         "        orders[case] = order = slope([r['tol_or_dt'] for r in rk], [r['error'] for r in rk])\n"
         "        print(f'    rk4: error ~ h^{order:.2f} over {len(rk)} steps (expected 4)')\n"
         "    for m in METHODS:\n"
         "        rr = usable(case, m)\n"
         "        if not rr:\n"
         "            continue\n"
         "        n = [r['n_rhs_evals'] for r in rr]\n"
         "        if len(rr) < 2 or max(n) < 1.5 * min(n):\n"
         "            print(f'    {m}: work nearly independent of the tolerance ({min(n)}..{max(n)} evaluations): '\n"
         "                  'its steps are set by stability, not accuracy')\n"
         "            continue\n"
         "        p = -slope(n, [r['error'] for r in rr])\n"
         "        print(f'    {m}: effective order p = {p:.1f} (error ~ N^-p, {len(rr)} runs; formal order '\n"
         "              f'{FORMAL_ORDER[m]})')"),
    code("plt = pyplot()\n"
         "fig, ax = plt.subplots(figsize=(6, 4))\n"
         "for case, marker in zip(orders, 'os'):\n"
         "    rk = [r for r in rows if r['case'] == case and r['method'] == 'rk4']\n"
         "    h = np.array([r['tol_or_dt'] for r in rk])\n"
         "    err = np.array([max(r['error'], ERROR_FLOOR / 10) for r in rk])\n"
         "    ax.loglog(h, err, marker=marker, label=f\"{case.split(':')[0]}: slope {orders[case]:.2f}\")\n"
         "ref = h[0] ** -4 * err[0] * h**4\n"
         "ax.loglog(h, ref, 'k:', label='slope 4')\n"
         "ax.axhline(ERROR_FLOOR, color='0.6', lw=0.8, ls='--')\n"
         "ax.set(xlabel='RK4 step h (s)', ylabel='error', title='RK4: error against step')\n"
         "ax.legend(fontsize=8)\nfig.tight_layout()\n"
         "display(Image(figure_bytes(fig, 'png', close=True)))"),
    md("## 4. Which method is cheapest at which accuracy\n\n"
       "For each target error, the run that reaches it with the least wall time, and the one with the "
       "fewest right-hand-side evaluations (the two rankings differ: a compiled fixed-step loop does many "
       "cheap evaluations, an implicit method few expensive ones with Jacobians and linear solves)."),
    code("TARGETS = (1e-4, 1e-6, 1e-8, 1e-10)\n"
         "for case in CASES:\n"
         "    print(case)\n"
         "    for target in TARGETS:\n"
         "        ok = [r for r in rows if r['case'] == case and r['error'] <= target]\n"
         "        if not ok:\n"
         "            print(f'    error <= {target:.0e}: no run')\n"
         "            continue\n"
         "        fast = min(ok, key=lambda r: r['wall_time'])\n"
         "        few = min(ok, key=lambda r: r['n_rhs_evals'])\n"
         "        print(f\"    error <= {target:.0e}: fastest {fast['method']} ({fast['wall_time']:.3f} s), \"\n"
         "              f\"fewest evaluations {few['method']} ({few['n_rhs_evals']})\")"),
    md("**Reading the results.** The dry parameters have a fast decaying mode (a stiffness ratio of about "
       "1e3). In the smooth case the explicit adaptive methods are therefore held to small steps by stability: "
       "their work barely changes from rtol 1e-4 to 1e-8, and the printout above says so instead of fitting "
       "an order. The implicit methods are not limited by stability and do the fewest evaluations at loose "
       "tolerances. RK4's error follows $h^4$ (the fitted slopes above) and, being one compiled loop, it "
       "is the fastest in wall time wherever its step is inside the stability interval; the scipy methods pay "
       "a Python-level cost per step that the evaluation counts do not show. For the stiff wet parameters "
       "(`m/nu ~ 1e-6 s`, cycles of minutes) an explicit step would be limited by `m/nu` over the whole "
       "cycle (the third case runs the implicit methods only); this is why `method=\"auto\"` takes `rodas4` "
       "above a stiffness ratio of 1e4 (see the README). The compiled `dp8` and `rodas4` do about the work "
       "of their scipy counterparts per step, plus the sub-steps that locate events and extrema, in a "
       "hundredth of the time."),
    code("print(f'notebook executed in {time.perf_counter() - _t_start:.1f} s')"),
]

nb = nbf.v4.new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                               "language": "python"}})
out = Path(__file__).with_name("work_precision.ipynb")
nbf.write(nb, out)
print(out)
