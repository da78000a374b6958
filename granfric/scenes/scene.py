"""Declarative scenes: one TOML file describes one numerical experiment.

A *scene* states the parameters, the drive protocol, the initial state, the
effects that are switched on, the duration and the outputs wanted.  Running a
scene (:func:`run_scene`) simulates only what it asks for:

* ``[effects] inertia = false`` integrates the quasi-static 2-D system
  (state ``(s, z)``, velocity from force balance ``k s = F(z, v)``, Eq. 2);
* ``[effects] stick = false`` integrates the sliding equations (Eqs. 1-3)
  with no stick handling at all (no event location);
* ``[effects] stress_coupling = false`` drops the ``A F_ext`` term of Eq. (7)
  (the parameters used have ``A = 0``);
* a scene whose ``[output]`` asks only for ``analytic`` quantities (fixed
  point Eq. 8, ``k_star`` Eq. 9, ``k_star_quasistatic`` Eq. 10, ``F_c``
  Eq. 11, ``hopf_omega``) does no integration;
* a scene that keeps inertia although its time scale ``max(sqrt(m/k), m/nu)``
  is far (``> INERTIA_NOTE_RATIO``, :mod:`~granfric.scenes.inertia`) below
  every other time scale of the run (``eta``, ``nu/k``, ``R/V``, the drive's
  step and hold times) gets a note in
  :attr:`SceneResult.notes` saying that ``m = 0`` gives the same answer
  faster, with the measured speed-up and the difference of the summaries
  (``[run] inertia_note = "measure"``, the default) or the time-scale ratio
  only (``"estimate"``).

The built-in scenes (``granfric/scenes/*.toml``) reproduce the figures of the
paper and are named after their LaTeX labels (``f1`` ... ``f12``,
``frelax``); ``granfric scenes`` lists them, ``granfric scenes --show f2``
prints one so that it can be copied and edited.

This module is the public loading and running API; the work is done by
:mod:`~granfric.scenes.schema` (the dataclasses), :mod:`~granfric.scenes.parse`
(one parser per table), :mod:`~granfric.scenes.load`,
:mod:`~granfric.scenes.run` (with :mod:`~granfric.scenes.variant`,
:mod:`~granfric.scenes.batch` and :mod:`~granfric.scenes.inertia`) and
:mod:`~granfric.scenes.result`.

Schema
------
All values are SI (kg, m, s, N).  Unknown tables or keys are errors that name
the key and list the valid ones.

``[scene]``
    ``name`` (str; default: the file name), ``description`` (str, one line),
    ``figure`` (str, the paper's LaTeX label, e.g. ``"fig:f2"``), ``notes``
    (str, free text: where the numbers come from, choices made).
``[params]``
    ``preset`` (``"dry"``, ``"dry_fit"``, ``"wet"``, ``"relax"``) plus any
    parameter overrides (``nu eta m R z_m beta k V F_d A``).  Without a preset
    every parameter except ``F_d`` and ``A`` (default 0) must be given.
    Or ``model`` (a model file: a built-in name of ``granfric models`` or a
    path), a ``preset`` of that model, and overrides of its parameters (its
    own, ``m``, ``k``, ``V``): every other table then means the same for that
    model (its first state variable in place of ``z``).
``[drive]`` (optional; default: constant ``V`` of ``[params]``)
    ``V`` (constant drive velocity; the same as ``[params] V``) **or**
    ``steps = [[t0, V0], [t1, V1], ...]`` (piecewise-constant drive velocity,
    ``t0 = 0``, times increasing, ``V > 0``; ``[params] V`` becomes ``V0``),
    and optionally ``hold_from = t``: from time ``t`` on the plate is held at
    rest with the applied stress kept constant (the experiment of
    ``fig:frelax``).
``[initial]`` (optional; default ``"rest"``, ``"steady"`` for a law that cannot stick)
    ``state = "rest"``: at rest, the spring relaxed, each state variable at
    the lower bound of its range (the paper's compacted ``s = v = z = 0``);
    ``state = "steady"``: steady sliding, the spring stretch perturbed by
    :func:`granfric.simulate`'s default relative perturbation;
    ``state = "fixed_point"``: the steady-sliding fixed point (Eq. 8) with
    ``z0 = z_c + dz``; ``dz`` is a number or a list of numbers (one run per
    value; the paper's ``z_0 = z_c - epsilon`` is ``dz = -epsilon``; a
    model file's first state variable);
    ``state = "explicit"``: ``s`` and ``z`` (a model file: each of its state
    variables) and ``v >= 0`` (default 0).
``[effects]`` (optional; defaults from the parameters)
    ``inertia`` (default ``m > 0``; false integrates ``m = 0``), ``stick``
    (default true), ``stress_coupling`` (default ``A > 0``; false integrates
    ``A = 0``; an error for a model without a parameter ``A``).  Switching an
    effect on that the parameters cannot carry (``inertia = true`` with
    ``m = 0``) is an error.
``[run]``
    ``t_end`` (required unless the scene is analytic-only or a phase
    diagram; > 0), ``method`` (``"auto"`` default, or a method of
    :func:`granfric.simulate`), ``dt`` (fixed step, > 0), ``rtol`` (0 < rtol <
    1, default 1e-8), ``atol`` (> 0), ``max_steps`` (int > 0), ``n_out``
    (output points, int >= 2), ``inertia_note`` (``"measure"``,
    ``"estimate"`` or ``"off"``; it compares the paper's time scales: a
    model file's scene takes ``"off"`` only, its default).
``[output]``
    ``series`` (subset of ``t s x spring_force v z stuck``: the time series
    kept and written by ``--csv``), ``summary`` (bool; default true unless the
    table lists ``analytic`` only), ``plot`` (a plot kind: ``"timeseries"``,
    ``"force_velocity"``, ``"slip_velocity"``, ``"amplitude"``,
    ``"phase_diagram"``; ``force_velocity``, ``slip_velocity`` and
    ``amplitude`` draw the paper's Eqs. 2 and 9: the paper's parameters
    only), ``plot_window`` (``[t_start, t_stop]``, s: the
    time range drawn by time-series plots), ``analytic`` (subset of ``fixed_point k_star
    k_star_quasistatic F_c hopf_omega``).
``[sweep]`` (optional: one run per value of one parameter)
    ``param`` (a parameter name, default ``"V"``) and either ``values`` (list)
    or ``range = [first, last, n]`` with ``spacing = "log"`` (default) or
    ``"linear"``.  Combined with a list of ``dz``, every pair is run.
``[phase]`` (optional: a simulated phase diagram, :func:`granfric.phase_diagram`)
    ``v_min v_max k_min k_max`` (> 0), ``n_v n_k`` (grid size, int >= 2),
    ``dz`` (one or two perturbations of ``z`` at the fixed point, the
    perturbation-dependence test of ``fig:f7``), ``periods`` (integration
    length in units of the slowest time scale of each point).

Example::

    [scene]
    name = "my_run"
    description = "dry stick-slip at a stiffer spring"
    [params]
    preset = "dry"
    k = 300.0
    [run]
    t_end = 10.0
    [output]
    series = ["s", "v", "z"]
    plot = "timeseries"
"""
from __future__ import annotations

from granfric.scenes.builtin import SCENE_DIR, SceneError, builtin_scenes, resolve_scene, scene_text
from granfric.scenes.inertia import INERTIA_NOTE_RATIO, inertia_note
from granfric.scenes.load import load_scene, scene_from_text, with_overrides
from granfric.scenes.result import SceneResult, SceneRun
from granfric.scenes.run import analytic_values, run_scene
from granfric.scenes.schema import (
    ANALYTIC,
    INERTIA_NOTES,
    PLOTS,
    SERIES,
    STATES,
    Effects,
    InitialSpec,
    OutputSpec,
    PhaseSpec,
    RunSpec,
    Scene,
    SweepSpec,
)
from granfric.scenes.variant import initial_state

__all__ = [
    "ANALYTIC",
    "INERTIA_NOTES",
    "INERTIA_NOTE_RATIO",
    "PLOTS",
    "SCENE_DIR",
    "SERIES",
    "STATES",
    "Effects",
    "InitialSpec",
    "OutputSpec",
    "PhaseSpec",
    "RunSpec",
    "Scene",
    "SceneError",
    "SceneResult",
    "SceneRun",
    "SweepSpec",
    "analytic_values",
    "builtin_scenes",
    "inertia_note",
    "initial_state",
    "load_scene",
    "resolve_scene",
    "run_scene",
    "scene_from_text",
    "scene_text",
    "with_overrides",
]
