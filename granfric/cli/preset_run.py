"""``granfric simulate PRESET --model NAME_OR_PATH --t-end T``: one run of a model file's preset, and the
files of a run of any model (``--csv``, ``--plot``).

JSON contract (one object, SI units, ``null`` where undefined): ``model``,
``preset``, ``params`` (the model's own parameters, then ``m``, ``k``, ``V``),
``method``, ``rtol``, ``stats`` (``n_steps``, ``n_rhs_evals``, ``n_jac_evals``,
``n_events``), ``summary`` (:meth:`granfric.simulation.summary.Summary.as_dict` of
:func:`granfric.summarize` over the window after ``--transient``: ``regime``, ``reason``, ``period``,
``period_from``, ``v_max``, ``n_slips``, ``stick_fraction``, ``spring_force_min``, ``spring_force_max``,
``transient`` (the window's start, s), ...),
``events`` (``t``, ``kind``, ``residual``), ``can_stick`` and ``units``.
"""
from __future__ import annotations

from granfric.cli.common import UsageError, check_method, dump_json, model_params_from_args, write_files
from granfric.simulation.methods import METHODS

__all__ = ["drive_from_args", "parse_steps", "run_csv", "run_plot", "run_preset"]


def run_csv(run) -> str:
    """The CSV text of a run: ``t`` and every state column, with its unit in the header."""
    head = ",".join(["t"] + [f"{n} [{u}]" for n, u in zip(run.names, run.units)])
    rows = (",".join(f"{x:.17g}" for x in (t, *y)) for t, y in zip(run.t, run.y))
    return head + "\n" + "\n".join(rows) + "\n"


def run_plot(run, path: str) -> bytes:
    """The figure of a run (v and the spring force against t), as bytes in the format of ``path``'s suffix."""
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    ax1.plot(run.t, run.column("v"))
    ax1.set_ylabel("v (m/s)")
    ax2.plot(run.t, run.params["k"] * run.column("s"))
    ax2.set_ylabel("spring force k s (N)")
    ax2.set_xlabel("t (s)")
    ax1.set_title(f"model {run.model.name}, k = {run.params['k']:g} N/m, V = {run.params['V']:g} m/s")
    buf = io.BytesIO()
    fig.savefig(buf, format=path.rsplit(".", 1)[-1] if "." in path else "png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def parse_steps(text: str) -> tuple[tuple[float, float], ...]:
    """``--steps T:V,T:V,...`` as ``(t, V)`` pairs, or a :class:`UsageError` naming the bad item."""
    out = []
    for item in text.split(","):
        parts = item.split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            out.append((float(parts[0]), float(parts[1])))
        except ValueError:
            raise UsageError(f"--steps item {item!r}: need T:V (a time in s and a velocity in m/s)") from None
    return tuple(out)


def drive_from_args(args):
    """The :class:`~granfric.simulation.drive.Drive` of ``--steps`` and ``--hold-from`` (None when neither)."""
    from granfric.simulation.drive import Drive

    if args.steps is None and args.hold_from is None:
        return None
    segments = parse_steps(args.steps) if args.steps else ()
    if segments and segments[0][0] != 0.0:
        raise UsageError(f"--steps must start at T = 0, got T = {segments[0][0]!r}")
    return Drive(segments=segments, hold_from=args.hold_from)


def run_preset(args) -> int:
    """The ``--model`` branch of ``granfric simulate`` (the positional names one of the model's presets)."""
    from granfric.simulation.integrate import simulate
    from granfric.simulation.result import IntegrationError
    from granfric.simulation.summary import summarize

    if args.t_end is None or not args.t_end > 0:
        raise UsageError("--model needs --t-end T (s, > 0): the duration of the run")
    method = check_method(args.method, tuple(METHODS))      # one run: every method of simulate
    drive = drive_from_args(args)
    model, p = model_params_from_args(args)
    if drive is not None and drive.segments:
        p = p.replace(V=drive.segments[0][1])      # the first step's velocity is the model's V
    try:
        run = simulate(p, args.t_end, y0="steady", method=method, rtol=args.rtol, drive=drive)
        summary = summarize(run, transient=args.transient)
    except (IntegrationError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    files: list[tuple[str, bytes | str]] = [(args.plot, run_plot(run, args.plot))] if args.plot else []
    if args.csv:
        files.append((args.csv, run_csv(run)))
    out = {"model": model.name, "preset": args.preset, "params": dict(p), "method": run.method, "rtol": run.rtol,
           "stats": {"n_steps": run.n_steps, "n_rhs_evals": run.n_rhs, "n_jac_evals": run.n_jac,
                     "n_events": len(run.events)},
           "summary": summary.as_dict(), "can_stick": run.can_stick,
           "events": [{"t": e.t, "kind": e.kind, "residual": e.residual} for e in run.events],
           "units": {**{q.name: q.unit for q in model.all_parameters}, **dict(zip(run.names, run.units))}}
    write_files(files)
    if args.json:
        print(dump_json(out))
        return 0
    sm = summary
    print(f"model {model.name!r}, preset {args.preset!r}: {run.n_steps} steps ({run.method}, rtol {run.rtol:g}), "
          f"{len(run.events)} stick/slip events")
    print(f"  {sm.regime} ({sm.reason})")
    print(f"  period {sm.period if sm.period is None else format(sm.period, '.6g')} s "
          f"(from {sm.period_from}), v_max {sm.v_max:.6g} m/s, stick fraction {sm.stick_fraction:.3g}, "
          f"spring force {sm.spring_force_min:.6g} .. {sm.spring_force_max:.6g} N")
    return 0
