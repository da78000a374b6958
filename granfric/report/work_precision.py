"""Work-precision diagrams of the integrators of :func:`granfric.simulate`.

For each method and each tolerance (adaptive methods) or step (``"rk4"``) one
run is made and its error is measured against a reference run, DOP853 at
``rtol = 1e-13`` (absolute tolerances ``rtol * (F_0/k, V, z_m)``, the default
of :func:`granfric.simulate`):

``measure="state"`` (smooth trajectories, no stick-slip transition)
    scaled error of the final state,
    ``max_i |y_i(t_end) - y_i^ref(t_end)| / max(|y_i^ref(t_end)|, c_i)`` with
    ``c = (F_0/k, V, z_m)`` (``F_0 = F_d + beta z_m/R``), i.e. the relative
    error, floored at the natural size of each component.
``measure="period"`` (non-smooth stick-slip trajectories)
    relative error of the stick-slip period of :func:`granfric.summarize`
    (mean interval between located slip events after the transient).
``measure="auto"``
    ``"period"`` if the reference run has stick/slip transitions, else ``"state"``.

The reference error itself is ~1e-13 to 1e-12; errors below that floor are
not meaningful (the table marks them).

Work is reported both as the number of evaluations of the sliding right-hand
side (``n_rhs_evals``: RK4 counts 4 per step plus the sub-steps that locate
the events and extrema; a step at rest, the exact flow of the field at rest,
counts one)
and as the wall time of the :func:`simulate` call (best of ``repeat``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from granfric.model.paper import state_scales
from granfric.model.params import ParameterError, Params, preset
from granfric.report.plots import figure_bytes, pyplot
from granfric.simulation.integrate import default_rk4_step, fixed_point_state, simulate
from granfric.simulation.summary import summarize

__all__ = [
    "DEFAULT_METHODS",
    "DEFAULT_TOLERANCES",
    "REFERENCE_RTOL",
    "ReportSection",
    "plot_work_precision",
    "work_precision",
    "write_report_section",
]

DEFAULT_METHODS = ("rk4", "dp8", "rodas4", "rk45", "dop853", "radau", "bdf")
#: the methods compiled with the kernels (their first call compiles or loads them, outside the timings)
COMPILED_METHODS = ("dp8", "rodas4")
DEFAULT_TOLERANCES = (1e-4, 1e-6, 1e-8, 1e-10)
#: step multipliers of :func:`granfric.simulation.integrate.default_rk4_step` used for rk4 by default
DEFAULT_DT_FACTORS = (4.0, 2.0, 1.0, 0.5, 0.25)
#: the tolerances and RK4 step multipliers of a quick report
QUICK_TOLERANCES = (1e-4, 1e-8)
QUICK_DT_FACTORS = (2.0, 0.5)
REFERENCE_RTOL = 1e-13
#: the reference of a stiff case (an explicit reference would take hours): scipy Radau at this rtol
STIFF_REFERENCE = ("radau", 1e-12)
#: the methods of the stiff case (the explicit ones are held to steps of ~1e-5 s there)
STIFF_METHODS = ("rodas4", "radau", "bdf")
#: errors below this are at the accuracy of the reference run
ERROR_FLOOR = 1e-12
#: resolution of the work-precision figure (dots per inch)
WP_DPI = 110


def _scale(p: Params) -> np.ndarray:
    """``(F_0/k, V, z_m)``: the floors of the scaled final-state error."""
    return state_scales(p)


def _timed(fn, repeat):
    best = math.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def work_precision(params: Params, t_end: float, *, methods=DEFAULT_METHODS,
                   tolerances=DEFAULT_TOLERANCES, dts=None, y0=None, measure: str = "auto",
                   transient: float = 0.5, repeat: int = 1, case: str | None = None,
                   reference: tuple[str, float] = ("dop853", REFERENCE_RTOL)) -> list[dict]:
    """Error against a reference run (default DOP853 at rtol = 1e-13) versus work, per method and tolerance.

    Parameters
    ----------
    params : Params
    t_end : float
        Duration of every run (s).
    methods : sequence of str
        Methods of :func:`granfric.simulate` (not ``"auto"``).
    tolerances : sequence of float
        ``rtol`` values of the adaptive methods (``atol`` is the default
        ``rtol * (F_0/k, V, z_m)``).
    dts : sequence of float, optional
        RK4 steps (s); default ``default_rk4_step * (4, 2, 1, 1/2, 1/4)``
        (``default_rk4_step = min(0.5/lambda_fast, t_end/1000)``; 4x is still inside
        the RK4 stability interval ``2.78/lambda_fast``).
    y0 : array_like, optional
        Initial state (default: at rest, see :func:`granfric.simulate`).
    measure : {"auto", "state", "period"}
        Error measure, see the module docstring.
    transient : float
        Transient fraction for the period (``summarize``).
    repeat : int
        Wall time = best of ``repeat`` identical runs.
    case : str, optional
        Label stored in every row (default: the measure).
    reference : (str, float)
        Method and rtol of the reference run (a scipy method: independent of the compiled ones).

    Returns
    -------
    list of dict
        One row per run: ``method``, ``tol_or_dt`` (rtol, or the RK4 step in s),
        ``error`` (dimensionless, see ``measure``), ``n_rhs_evals``,
        ``wall_time`` (s), plus ``measure``, ``case`` and ``reference``
        (the reference value: final state or period).

    Raises
    ------
    ParameterError
        Unknown method or measure, bad tolerance/step, or ``measure="period"``
        on a run without a period.
    """
    methods = tuple(methods)
    tols, dts = _checked_settings(params, t_end, methods, tolerances, dts, measure, repeat)
    ref = simulate(params, t_end, y0=y0, method=reference[0], rtol=reference[1])
    measure, error, kw, ref_value = _error_measure(ref, params, t_end, measure, transient)
    if "rk4" in methods:   # compile / load the numba cache outside the timings
        simulate(params, min(t_end, 100 * dts[0]), y0=y0, method="rk4", dt=dts[0])
    for m in set(methods) & set(COMPILED_METHODS):
        simulate(params, 1e-3 * t_end, y0=y0, method=m, partial=True)
    rows = []
    for m in methods:
        for x in dts if m == "rk4" else tols:
            setting: dict[str, Any] = {"dt": x} if m == "rk4" else {"rtol": x}
            r, w = _timed(partial(simulate, params, t_end, y0=y0, method=m, **setting, **kw), repeat)
            rows.append({"method": m, "tol_or_dt": x, "error": error(r),
                         "n_rhs_evals": int(r.stats["n_rhs_evals"]), "wall_time": w,
                         "measure": measure, "case": case or measure, "reference": ref_value})
    return rows


def _checked_settings(params: Params, t_end: float, methods: tuple, tolerances, dts, measure: str,
                      repeat) -> tuple[list[float], list[float]]:
    """The validated rtol values and RK4 steps (default: :data:`DEFAULT_DT_FACTORS` times :func:`default_rk4_step`)."""
    for m in methods:
        if m not in DEFAULT_METHODS:
            raise ParameterError(f"method {m!r} not allowed here; valid methods: {', '.join(DEFAULT_METHODS)}")
    if measure not in ("auto", "state", "period"):
        raise ParameterError(f"measure = {measure!r}; valid values: auto, state, period")
    if not (isinstance(repeat, int) and repeat >= 1):
        raise ParameterError(f"repeat = {repeat!r}: need an integer >= 1")
    tols = [float(x) for x in tolerances]
    if any(not (0.0 < x < 1.0) for x in tols):
        raise ParameterError(f"tolerances {tols!r}: need 0 < rtol < 1")
    if dts is None:
        d0 = default_rk4_step(params, t_end)
        dts = [d0 * f for f in DEFAULT_DT_FACTORS]
    dts = [float(x) for x in dts]
    if any(not (math.isfinite(x) and x > 0.0) for x in dts):
        raise ParameterError(f"dts {dts!r}: need finite steps > 0 (s)")
    return tols, dts


def _error_measure(ref, params: Params, t_end: float, measure: str, transient: float):
    """``(measure, error(run), extra simulate keywords, reference value)`` of the module docstring's measures."""
    if measure == "auto":
        measure = "period" if ref.transitions else "state"
    if measure == "state":
        yref = np.array([ref.s[-1], ref.v[-1], ref.z[-1]])
        den = np.maximum(np.abs(yref), _scale(params))

        def state_error(r):
            y = np.array([r.s[-1], r.v[-1], r.z[-1]])
            return float(np.max(np.abs(y - yref) / den))
        return measure, state_error, {"t_eval": [float(t_end)]}, yref.tolist()
    Pref = summarize(ref, transient=transient).period
    if Pref is None:
        raise ParameterError("measure='period' needs a run with at least two slips after the transient; "
                             "lengthen t_end or use measure='state'")

    def period_error(r):
        P = summarize(r, transient=transient).period
        return math.inf if P is None else abs(P - Pref) / Pref
    return measure, period_error, {}, Pref


def plot_work_precision(rows: list[dict], path) -> Path:
    """Log-log work-precision plot: error vs wall time and vs n_rhs_evals, one line per method.

    One row of two panels per distinct ``case`` in ``rows``.  Written
    atomically (PNG unless the suffix says otherwise).  Errors are clipped to
    :data:`ERROR_FLOOR` / 10 for display (the reference's own accuracy).
    """
    from granfric._io import atomic_write

    plt = pyplot()
    path = Path(path)
    cases = list(dict.fromkeys(r.get("case", r.get("measure", "")) for r in rows))
    fig, axes = plt.subplots(len(cases), 2, figsize=(11, 4.2 * len(cases)), squeeze=False)
    markers = dict(zip(DEFAULT_METHODS, "oPXsD^v"))
    colors = {m: f"C{i}" for i, m in enumerate(DEFAULT_METHODS)}   # one colour per method in every panel
    for ic, case in enumerate(cases):
        sub = [r for r in rows if r.get("case", r.get("measure", "")) == case]
        meas = sub[0].get("measure", "")
        for m in dict.fromkeys(r["method"] for r in sub):
            rr = [r for r in sub if r["method"] == m]
            err = np.array([max(r["error"], ERROR_FLOOR / 10) for r in rr])
            lab = m + (" (dt)" if m == "rk4" else " (rtol)")
            for ax, key in zip(axes[ic], ("wall_time", "n_rhs_evals")):
                ax.loglog([r[key] for r in rr], err, marker=markers.get(m, "o"), label=lab, color=colors.get(m))
        for ax, xl in zip(axes[ic], ("wall time (s)", "right-hand side evaluations")):
            ax.axhline(ERROR_FLOOR, color="0.6", lw=0.8, ls="--")
            ax.set_xlabel(xl)
            ax.set_ylabel("relative period error" if meas == "period" else "scaled final-state error")
            ax.set_title(str(case), fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
        axes[ic][0].legend(fontsize=8)
    fig.tight_layout()
    return atomic_write(path, figure_bytes(fig, path, dpi=WP_DPI, close=True))


def format_table(rows: list[dict]) -> str:
    """Markdown table of work-precision rows."""
    lines = ["| case | method | rtol or dt | error | RHS evaluations | wall time (s) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        x = f"dt = {r['tol_or_dt']:.3g} s" if r["method"] == "rk4" else f"rtol = {r['tol_or_dt']:.0e}"
        e = r["error"]
        es = f"{e:.2e}" + (" (at reference floor)" if e < ERROR_FLOOR else "")
        lines.append(f"| {r.get('case', '')} | {r['method']} | {x} | {es} | {r['n_rhs_evals']} | "
                     f"{r['wall_time']:.3f} |")
    return "\n".join(lines) + "\n"


#: (label, params, t_end, initial state) of the two cases of the report
def report_cases():
    """The three cases of the report section: ``(label, params, t_end, y0, measure, methods, reference)``.

    ``smooth``: fig:f5 parameters (dry, V = 50 mm/s), from the fixed point with
    z shifted by -1e-7 m as in the caption: a growing inertial oscillation with
    v > 0 throughout (no event), 0.5 s (~9 periods).
    ``stick-slip``: fig:f2 parameters (dry preset), from rest, 12 s (~6 cycles),
    period after the transient (first half).
    ``stiff``: fig:f8 parameters (wet, V = 0.2 um/s, k = 110 N/m, with inertia:
    fast scale ~1e-5 s, period ~221 s), from rest, 3000 s, period after the
    transient; the implicit methods only, against scipy Radau at rtol 1e-12.
    """
    dry = preset("dry")
    f5 = dry.replace(V=50e-3)
    f8 = preset("wet").replace(V=0.2e-6, k=110.0)
    default = ("dop853", REFERENCE_RTOL)
    return [("smooth: fig:f5 (V = 50 mm/s), final state at 0.5 s", f5, 0.5, fixed_point_state(f5, -1e-7), "state",
             DEFAULT_METHODS, default),
            ("non-smooth: fig:f2 stick-slip period, 12 s", dry, 12.0, None, "period", DEFAULT_METHODS, default),
            ("stiff: fig:f8 stick-slip period (wet, inertia), 3000 s", f8, 3000.0, None, "period", STIFF_METHODS,
             STIFF_REFERENCE)]


@dataclass(frozen=True)
class ReportSection:
    """What :func:`write_report_section` wrote: the file names (relative to ``out``) and the rows measured."""

    files: list[str]
    rows: list[dict]


def write_report_section(out: Path, log, *, quick: bool = False) -> ReportSection:
    """Write ``work_precision.md`` and ``work_precision.png`` into ``out``.

    ``quick``: two tolerances (:data:`QUICK_TOLERANCES`) and two RK4 steps
    (:data:`QUICK_DT_FACTORS`) instead of the defaults.
    """
    from granfric._io import atomic_write

    out = Path(out)
    t0 = time.perf_counter()
    rows = []
    tols = QUICK_TOLERANCES if quick else DEFAULT_TOLERANCES
    factors = QUICK_DT_FACTORS if quick else DEFAULT_DT_FACTORS
    for label, p, T, y0, meas, methods, reference in report_cases():
        dts = [default_rk4_step(p, T) * f for f in factors]
        rows += work_precision(p, T, y0=y0, measure=meas, case=label, tolerances=tols, dts=dts, methods=methods,
                               reference=reference)
    plot_work_precision(rows, out / "work_precision.png")
    text = ("# Work-precision of the integrators\n\n"
            "Error against DOP853 at rtol = 1e-13 (the stiff case: scipy Radau at rtol = 1e-12; see "
            "`granfric.report.work_precision`): for the smooth case the scaled error of the final state, for the "
            "stick-slip cases the relative error of the period. "
            f"Adaptive methods at rtol = {', '.join(f'{x:g}' for x in tols)} (atol = rtol (F_0/k, V, z_m)); "
            f"RK4 at {', '.join(f'{f:g}' for f in factors)} "
            "times its default step min(0.5/lambda_fast, t_end/1000). The dry parameters have a fast "
            "decaying mode (stiffness ratio ~1e3): in the smooth case the explicit adaptive methods are held "
            "to small steps by stability, so their work hardly changes from rtol 1e-4 to 1e-8. Wall times: "
            "RK4, dp8 and rodas4 run as compiled numba loops (dp8 and rodas4 locate their events and extrema on "
            "extra sub-steps, counted in their evaluations), the scipy methods step in Python (on the compiled "
            "right-hand side), so most of the wall-time gap is interpreter overhead; the evaluation counts "
            "compare the methods themselves. Errors below ~1e-12 (dashed line) are at the accuracy of the "
            "reference.\n\n"
            "![work-precision](work_precision.png)\n\n" + format_table(rows))
    atomic_write(out / "work_precision.md", text)
    best: dict[tuple[str, str], dict] = {}
    for r in rows:
        if r["error"] <= 1e-8:
            b = best.get((r["case"], r["method"]))
            if b is None or r["wall_time"] < b["wall_time"]:
                best[(r["case"], r["method"])] = r
    for (case, m), r in best.items():
        log(f"work-precision [{case.split(':')[0]}] {m}: error {r['error']:.1e} in {r['wall_time']:.3f} s, "
            f"{r['n_rhs_evals']} RHS evaluations")
    log(f"work-precision: {len(rows)} runs in {time.perf_counter() - t0:.1f} s")
    return ReportSection(["work_precision.md", "work_precision.png"], rows)
