"""The grid of a parameter scan: its axes, its blocks, and everything that fixes its result.

An axis is written ``NAME=MIN:MAX:N[:SPACING]`` (``SPACING`` ``lin``, the
default, or ``log``), e.g. ``V=1e-6:1e-2:64:log``; ``NAME`` is a parameter
of the model the scan integrates (:class:`granfric.model.spec.Model`, its own
parameters and ``m``, ``k``, ``V``; the paper's model is the file ``lzh``, or
``lzh-coupled`` with ``A != 0``).  The grid is the outer product of
the axes, in the order given (the first axis varies slowest).  It is cut into
blocks of at most ``chunk`` points, hyper-rectangles filled from the last axis
first; a block is the unit of work (one batch call) and one chunk of the store.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from granfric.model.errors import ParameterError
from granfric.model.values import ModelParams

if TYPE_CHECKING:
    from granfric.model.spec import Model

__all__ = ["CPU_SECONDS_PER_POINT", "DEFAULT_CHUNK", "DEFAULT_METHOD", "MAX_AXIS_POINTS", "MAX_POINTS", "SPACINGS",
           "Axis", "ScanSpec", "axis_from_values", "model_identity", "parse_axis"]

#: accepted spacings of an axis
SPACINGS = ("lin", "log")
#: default points per block
DEFAULT_CHUNK = 64
#: most points a scan may have (the store's done mask and the client's bookkeeping stay small)
MAX_POINTS = 10**9
#: most points of one axis (its values are held as a tuple of floats: 1e6 take about 30 MB)
MAX_AXIS_POINTS = 10**6
#: CPU seconds per point of a scan, for the estimate of a refusal: the README's measured scans (dry rk4 6.3e5
#: steps at 3.9e-8 s, 0.025 s; wet rodas4 7.4e4 steps at 5.3e-7 s, 0.039 s)
CPU_SECONDS_PER_POINT = 0.03
#: the method of a scan unless one is given: the batch's rule per point (:func:`granfric.scenes.phase.point_method`)
DEFAULT_METHOD = "auto"


@dataclass(frozen=True)
class Axis:
    """One axis of a scan.

    Attributes
    ----------
    name : str
        The parameter (a parameter of the scan's model).
    values : tuple of float
        Its grid values (SI).
    spacing : str
        ``"lin"``, ``"log"``, or ``"values"`` for an explicit list.
    unit : str
        The SI unit of the parameter (a :class:`ScanSpec` sets it from its model's
        :class:`~granfric.model.spec.Parameter`).
    """

    name: str
    values: tuple[float, ...]
    spacing: str = "values"
    unit: str = ""

    @property
    def size(self) -> int:
        return len(self.values)


def _number(text: str, item: str, what: str) -> float:
    try:
        val = float(text)
    except ValueError:
        raise ParameterError(f"axis {item!r}: {what} {text!r} is not a number") from None
    if not math.isfinite(val):
        raise ParameterError(f"axis {item!r}: {what} must be finite, got {text!r}")
    return val


def _count(text: str, item: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise ParameterError(f"axis {item!r}: N {text!r} is not an integer") from None
    if n < 1:
        raise ParameterError(f"axis {item!r}: N must be >= 1, got {n}")
    if n > MAX_AXIS_POINTS:
        cost = n * CPU_SECONDS_PER_POINT
        raise ParameterError(f"axis {item!r}: N = {n:.3g} points is beyond {MAX_AXIS_POINTS:.0e} per axis "
                             f"(estimated {cost:.2g} CPU s at {CPU_SECONDS_PER_POINT:g} s per point for this axis "
                             "alone)")
    return n


def _spaced(lo: float, hi: float, n: int, spacing: str, item: str) -> tuple[float, ...]:
    """``n`` values from ``lo`` to ``hi`` (both included), evenly in ``spacing``."""
    import numpy as np
    if n == 1 and lo != hi:
        raise ParameterError(f"axis {item!r}: N = 1 needs MIN == MAX, got {lo:g} and {hi:g}")
    if n > 1 and not hi > lo:
        raise ParameterError(f"axis {item!r}: empty range, need MIN < MAX, got {lo:g} and {hi:g}")
    if spacing == "log":
        if lo <= 0:
            raise ParameterError(f"axis {item!r}: a log axis needs MIN > 0, got {lo:g}")
        vals = np.logspace(math.log10(lo), math.log10(hi), n)
    else:
        vals = np.linspace(lo, hi, n)
    return tuple(float(v) for v in vals)


def _unknown_parameter(item: str, name: str, model: Model) -> ParameterError:
    return ParameterError(f"axis {item!r}: {name!r} is not a parameter of model {model.name!r}; its parameters: "
                          f"{', '.join(model.parameter_names)}")


def _units(model: Model) -> dict[str, str]:
    """Parameter name -> SI unit of ``model``'s parameters (its own, then ``m``, ``k``, ``V``)."""
    return {p.name: p.unit for p in model.all_parameters}


def parse_axis(item: str, model: Model | None = None) -> Axis:
    """An :class:`Axis` from ``NAME=MIN:MAX:N[:lin|log]``.

    ``NAME`` is checked against ``model`` when it is given (the axis then takes
    the unit of the model's parameter); else the :class:`ScanSpec` checks it.

    Raises
    ------
    ParameterError
        Naming the item: malformed, unknown parameter, non-numeric or non-finite
        bounds, ``N < 1``, an empty range, a log axis with ``MIN <= 0``.
    """
    name, sep, rest = item.partition("=")
    name = name.strip()
    parts = rest.split(":")
    if not sep or not name or len(parts) not in (3, 4):
        raise ParameterError(f"malformed axis {item!r}: expected NAME=MIN:MAX:N[:lin|log], "
                             "e.g. V=1e-6:1e-2:64:log")
    units = _units(model) if model is not None else {name: ""}
    if model is not None and name not in units:
        raise _unknown_parameter(item, name, model)
    spacing = parts[3].strip() if len(parts) == 4 else "lin"
    if spacing not in SPACINGS:
        raise ParameterError(f"axis {item!r}: spacing {spacing!r}; valid spacings: {', '.join(SPACINGS)}")
    lo, hi = _number(parts[0], item, "MIN"), _number(parts[1], item, "MAX")
    return Axis(name=name, values=_spaced(lo, hi, _count(parts[2], item), spacing, item), spacing=spacing,
                unit=units[name])


def axis_from_values(name: str, values) -> Axis:
    """An :class:`Axis` of explicit values (e.g. the V and k of a phase diagram)."""
    return Axis(name=name, values=tuple(float(v) for v in values), spacing="values")


def model_identity(model: Model) -> dict[str, str]:
    """``{"name", "digest"}`` of ``model``: the digest (SHA-256, 16 hex digits) of what fixes its runs.

    The digest covers the friction and evolution laws, the state variables, the
    parameters (name, unit, range) and the state ranges, each by :func:`sympy.srepr`:
    another file of the same name with other equations has another digest, a file
    that differs only in its comments, summary or defaults (the values are part of
    the scan's parameters) has the same.
    """
    import sympy as sp
    h = hashlib.sha256()
    for part in (model.friction, *model.evolution, *model.state_symbols(True)):
        h.update(sp.srepr(part).encode())
    for prm in model.all_parameters:
        h.update(repr((prm.name, prm.unit, prm.low, prm.high, prm.low_open, prm.high_open)).encode())
    for q in sorted(model.ranges):
        h.update(repr((q, *(sp.srepr(sp.sympify(b)) for b in model.ranges[q]))).encode())
    return {"name": model.name, "digest": h.hexdigest()[:16]}


@dataclass(frozen=True)
class ScanSpec:
    """Everything that fixes the result of a scan (not how or where it runs).

    Attributes
    ----------
    params : ModelParams
        Base values of the model scanned (``params.model``: a model file, the paper's ``lzh`` or
        ``lzh-coupled`` for :func:`granfric.preset`); each axis replaces its parameter.
    axes : tuple of Axis
        The grid, first axis slowest.
    preset : str or None
        The preset ``params`` came from (recorded, with the overrides in ``params``).
    method, rtol : str, float
        Batch method (:data:`~granfric.simulation.batch.BATCH_METHODS`, or ``"auto"``: the batch's rule per
        point, :func:`granfric.scenes.phase.point_method`) and the adaptive methods' tolerance.
    dz : tuple of float or None
        Perturbation(s) of the first state variable at steady sliding (its unit); None: the default of each
        point (:func:`granfric.scenes.phase_plan.default_dz`); :func:`granfric.scenes.phase_plan.perturbed_dz`.
    periods, t_end : float, float or None
        Run length per point (:func:`granfric.scenes.phase_plan.point_plan`; ``t_end`` None: per point).
    inertia : bool or None
        None: per point ``m > 0``; False: the quasi-static system (``m = 0``).
    stick : bool
    chunk : int
        Points per block.
    """

    params: ModelParams
    axes: tuple[Axis, ...]
    preset: str | None = None
    method: str = DEFAULT_METHOD
    rtol: float = 1e-8
    dz: tuple[float | None, ...] = (None,)
    periods: float = 40.0
    t_end: float | None = None
    inertia: bool | None = None
    stick: bool = True
    chunk: int = DEFAULT_CHUNK
    block_shape: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.params, ModelParams):
            raise ParameterError(f"params must be the values of a model (granfric.preset, Model.values), "
                                 f"got {type(self.params).__name__}")
        units = _units(self.model)
        for a in self.axes:
            if a.name not in units:
                raise _unknown_parameter(a.name, a.name, self.model)
        object.__setattr__(self, "axes", tuple(replace(a, unit=units[a.name]) for a in self.axes))
        _check_spec(self)
        object.__setattr__(self, "block_shape", _block_shape(self.shape, self.chunk))

    @property
    def model(self) -> Model:
        """The model scanned (``params.model``)."""
        return self.params.model

    # -- geometry ---------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.size for a in self.axes)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def block_grid(self) -> tuple[int, ...]:
        """Blocks along each axis."""
        return tuple(-(-n // c) for n, c in zip(self.shape, self.block_shape))

    @property
    def n_blocks(self) -> int:
        return math.prod(self.block_grid)

    def block_position(self, index: int) -> tuple[int, ...]:
        """The block's position in :attr:`block_grid` (C order)."""
        if not 0 <= index < self.n_blocks:
            raise ParameterError(f"block {index} outside 0 .. {self.n_blocks - 1}")
        pos = []
        for nb in reversed(self.block_grid):
            index, r = divmod(index, nb)
            pos.append(r)
        return tuple(reversed(pos))

    def block_slices(self, index: int) -> tuple[slice, ...]:
        """The grid indices of block ``index``, one slice per axis."""
        return tuple(slice(p * c, min((p + 1) * c, n))
                     for p, c, n in zip(self.block_position(index), self.block_shape, self.shape))

    # -- identity ---------------------------------------------------------
    def arguments(self) -> dict:
        """The arguments that fix the result, JSON-ready (see :meth:`canonical`): the model
        (:func:`model_identity`), the values, the axes and the run options (``rtol`` None with ``rk4``)."""
        axes = [{"name": a.name, "spacing": a.spacing, "values": list(a.values)} for a in self.axes]
        return {"model": model_identity(self.model), "params": dict(self.params), "preset": self.preset,
                "axes": axes, "method": self.method, "rtol": self.rtol if self.method != "rk4" else None,
                "dz": list(self.dz), "periods": self.periods, "t_end": self.t_end, "inertia": self.inertia,
                "stick": self.stick, "chunk": self.chunk}

    def canonical(self) -> str:
        """:meth:`arguments` as canonical JSON (sorted keys, no spaces; floats by ``repr``)."""
        return json.dumps(self.arguments(), sort_keys=True, separators=(",", ":"))

    def model_hash(self) -> str:
        """SHA-256 of the model's identity and the base parameter values (canonical JSON)."""
        values = {"model": model_identity(self.model), "params": dict(self.params)}
        text = json.dumps(values, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _check_spec(spec: ScanSpec) -> None:
    """Raise :class:`ParameterError` naming the first bad field of ``spec``."""
    from granfric.simulation.batch import BATCH_METHODS
    if not spec.axes:
        raise ParameterError("a scan needs at least one axis")
    names = [a.name for a in spec.axes]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"axis {dup[0]!r} given twice")
    for a in spec.axes:
        if not a.values:
            raise ParameterError(f"axis {a.name!r}: no values")
        for v in (min(a.values), max(a.values)):
            try:
                spec.params.replace(**{a.name: v})
            except ParameterError as exc:
                raise ParameterError(f"axis {a.name!r}: {exc}") from None
    if spec.inertia is False and "m" in names:
        raise ParameterError("axis 'm' with the quasi-static model (inertia off): the mass is not integrated")
    methods = (DEFAULT_METHOD, *BATCH_METHODS)
    if spec.method not in methods:
        raise ParameterError(f"method {spec.method!r}; a scan runs one of {', '.join(methods)}")
    if not (isinstance(spec.rtol, float) and 1e-15 <= spec.rtol < 1):
        raise ParameterError(f"rtol = {spec.rtol!r}: need 1e-15 <= rtol < 1")
    if not (1 <= len(spec.dz) <= 2 and all(d is None or math.isfinite(d) for d in spec.dz)):
        raise ParameterError(f"dz takes one or two finite perturbations (or None, each point's default), "
                             f"got {spec.dz!r}")
    if not (math.isfinite(spec.periods) and spec.periods > 0):
        raise ParameterError(f"periods must be > 0, got {spec.periods!r}")
    if spec.t_end is not None and not (math.isfinite(spec.t_end) and spec.t_end > 0):
        raise ParameterError(f"t_end must be a duration > 0 s, got {spec.t_end!r}")
    if not (isinstance(spec.chunk, int) and spec.chunk >= 1):
        raise ParameterError(f"chunk (points per block) must be an integer >= 1, got {spec.chunk!r}")
    n_points = math.prod(a.size for a in spec.axes)
    if n_points > MAX_POINTS:
        raise ParameterError(f"a scan takes at most {MAX_POINTS:.0e} points, got {n_points:.3g} (estimated "
                             f"{n_points * CPU_SECONDS_PER_POINT:.2g} CPU s at {CPU_SECONDS_PER_POINT:g} s per point)")


def _block_shape(shape: tuple[int, ...], chunk: int) -> tuple[int, ...]:
    """At most ``chunk`` points per block: whole trailing axes first, then part of the next one."""
    out = [1] * len(shape)
    room = chunk
    for i in reversed(range(len(shape))):
        out[i] = max(1, min(shape[i], room))
        room //= out[i]
        if out[i] < shape[i] or room < 1:
            break
    return tuple(out)
