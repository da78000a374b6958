"""What the integrators return: :class:`SimResult` with its :class:`Event` s, :class:`IntegrationError` and the
status of a run.

A run ends with one of the status codes of :mod:`granfric.simulation.codes`;
:func:`status_message` turns a code into the sentence stored in
:attr:`SimResult.status` (the table :data:`~granfric.simulation.codes.STATUS_MESSAGES`
is the only place where these words are written).
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from granfric.model.errors import GranfricError
from granfric.simulation.codes import EVENTS_PER_STEP, ST_OK, STATUS_MESSAGES

__all__ = ["Event", "IntegrationError", "ItemAccess", "SimResult", "merge_known_states", "state_units",
           "status_message"]


@cache
def state_units(model) -> tuple[str, ...]:
    """Units of ``(s, v, q...)``: m, m/s, and for each ``q`` the unit of a range bound that is one parameter.

    A state variable whose range is not bounded by a parameter alone gets ``"?"``
    (a model file does not state the units of its state variables).
    """
    import sympy as sp

    units = {p.name: p.unit for p in model.all_parameters}
    out = ["m", "m/s"]
    for q in model.state:
        unit = "?"
        for b in model.ranges.get(q, ()):
            b = sp.sympify(b)
            if isinstance(b, sp.Symbol) and b.name in units:
                unit = units[b.name]
        out.append(unit)
    return tuple(out)


class IntegrationError(GranfricError, ValueError):
    """The integration cannot go on: the message names the time, the state and a likely cause."""


def status_message(code: int, *, t: float = 0.0, max_steps: int = 0, method: str = "", detail: str = "") -> str:
    """The status sentence of a run that ended with ``code``.

    Parameters
    ----------
    code : int
        A status code of :mod:`granfric.simulation.codes` (``ST_OK``, ``ST_MAXSTEPS``, ...).
    t : float
        Time where the run stopped (s).
    max_steps : int
        The step budget of the run.
    method : str
        Name of the integration method.
    detail : str
        The solver's own explanation (``ST_SOLVER_FAILED``).

    Returns
    -------
    str
        ``"success"`` for ``ST_OK``, else a sentence naming the time and the cause.
    """
    return STATUS_MESSAGES[code].format(t=t, max_steps=max_steps, method=method, detail=detail,
                                        events_per_step=EVENTS_PER_STEP)


class ItemAccess(Mapping):
    """Read-only mapping view of a result dataclass: ``res["name"]`` is ``res.name``.

    The keys are the dataclass fields (in order) followed by the entries of
    :meth:`_extra_items`; ``keys()``, ``items()``, ``get()`` and ``in`` work as
    for a dict.
    """

    def _extra_items(self) -> dict[str, Any]:
        """Entries beyond the dataclass fields (none by default)."""
        return {}

    def _field_names(self) -> list[str]:
        """Dataclass fields that are items (all by default)."""
        return list(getattr(self, "__dataclass_fields__", {}))

    def __getitem__(self, key: str) -> Any:
        """The field or extra entry ``key``; :class:`KeyError` if there is none."""
        if key in self._field_names():
            return getattr(self, key)
        extra = self._extra_items()
        if key in extra:
            return extra[key]
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        """The keys: field names, then the extra entries."""
        yield from self._field_names()
        yield from self._extra_items()

    def __len__(self) -> int:
        """Number of keys."""
        return len(self._field_names()) + len(self._extra_items())


@dataclass(frozen=True)
class Event:
    """A transition of a run.

    Attributes
    ----------
    t : float
        Time (s).
    kind : str
        ``"stick"`` (v reached 0 and the slider stops), ``"slip"`` (release) or
        ``"hold"`` (the drive stops and the plate is held).
    residual : float
        Stick: the velocity at the located time before it is set to 0 (m/s).
        Slip: ``k s - F(0, q)`` at the located time (N).  Hold: 0.
    y : ndarray or None
        The state ``(s, v, q...)`` from which the next phase starts (None where the method does not
        record it: rk4 and the scipy methods).
    """

    t: float
    kind: str
    residual: float
    y: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class SimResult:
    """Trajectory and diagnostics of :func:`granfric.simulate`, for every model (SI units).

    Attributes
    ----------
    t : ndarray
        Sample times (s): every accepted step and every transition, or the requested output times.  A
        transition of the compiled engine is sampled twice at its time, the phase that ends and then the one
        that starts (``stuck`` of the last sample at that time is the new phase's).
    y : ndarray, shape (len(t), 2 + len(model.state))
        The state at ``t``, columns :attr:`names`.
    names, units : tuple of str
        ``("s", "v", *model.state)`` and their units (``"?"``: the model file states none).
    stuck : ndarray of bool
        True where the slider is at rest (stuck or held) on the interval that starts at that sample.
    events : tuple of Event
        The stick, slip and hold transitions, in time order.
    stats : dict
        ``method``, ``n_steps``, ``n_rhs_evals``, ``n_jac_evals``, ``n_rejected`` (None for the scipy
        implicit methods), ``n_events``, ``wall_time``, the method choice (``auto_reason``), ``dt``
        (rk4), the tolerances ``rtol`` and ``atol`` (per column; adaptive methods), ``inertia``,
        ``stick``, ``drive_segments``, ``hold_from``, event residuals (``event_residual_v_max`` in m/s,
        ``event_residual_g_max`` in N).
    status : str
        ``"success"`` or the sentence of the status that stopped a partial run.
    params : ModelParams
        The values integrated (``params.model`` is the model).
    status_code : int
        The status as a code of :mod:`granfric.simulation.codes` (``ST_OK`` on success).
    extrema : Extrema or None
        Located extrema and the states at phase boundaries
        (:class:`granfric.simulation.contract.Extrema`); the summaries read their extreme values from
        here and from the samples.
    drive : Drive or None
        The drive protocol (None: the constant ``params["V"]``).
    warnings : tuple of str
        What the run noticed and went on with (e.g. a state outside the model's range with
        ``on_range="warn"``); carried into the summaries.
    """

    t: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]
    units: tuple[str, ...]
    stuck: np.ndarray
    events: tuple[Event, ...]
    stats: dict
    status: str
    params: Any
    status_code: int = ST_OK
    extrema: Any = None
    drive: Any = None
    warnings: tuple = ()

    @classmethod
    def from_states(cls, t, y, params, *, stuck=None, transitions=(), stats=None, status: str = "success") -> SimResult:
        """A result made of given samples ``y`` (columns ``s, v, q...`` of ``params.model``) and ``(t, kind)``
        transitions (no residuals, no extrema): a reference run of another integrator, a synthetic trajectory."""
        model = params.model
        t = np.asarray(t, dtype=float)
        return cls(t=t, y=np.asarray(y, dtype=float), names=("s", "v", *model.state), units=state_units(model),
                   stuck=np.zeros(t.size, bool) if stuck is None else np.asarray(stuck, bool),
                   events=tuple(Event(float(tt), str(k), 0.0) for tt, k in transitions), stats=dict(stats or {}),
                   status=status, params=params)

    @property
    def model(self):
        """The model integrated (``params.model``)."""
        return self.params.model

    def column(self, name: str) -> np.ndarray:
        """The samples of the variable ``name`` (``"s"``, ``"v"`` or a state variable of the model)."""
        if name not in self.names:
            raise KeyError(f"no variable {name!r}; the run has {', '.join(self.names)}")
        return self.y[:, self.names.index(name)]

    @property
    def s(self) -> np.ndarray:
        """Spring stretch ``s = X(t) - x`` (m)."""
        return self.y[:, 0]

    @property
    def v(self) -> np.ndarray:
        """Slider velocity (m/s)."""
        return self.y[:, 1]

    @property
    def z(self) -> np.ndarray:
        """Dilatancy z (m): the state variable ``z`` of the paper's model."""
        return self.column("z")

    @property
    def x(self) -> np.ndarray:
        """Slider position ``x = X(t) - s`` (m), the drive at ``X(0) = 0``."""
        from granfric.simulation.drive import Drive

        return (self.drive or Drive()).position(self.t, self.params["V"]) - self.s

    @property
    def spring_force(self) -> np.ndarray:
        """Spring force ``k s`` (N)."""
        return self.params["k"] * self.s

    @property
    def transitions(self) -> list[tuple[float, str]]:
        """``(t, kind)`` of each event."""
        return [(e.t, e.kind) for e in self.events]

    def event_times(self, kind: str) -> np.ndarray:
        """Times (s) of the events of ``kind`` (``"stick"``, ``"slip"`` or ``"hold"``)."""
        return np.array([e.t for e in self.events if e.kind == kind])

    @property
    def method(self) -> str:
        """The method that ran (``"auto"`` resolved)."""
        return str(self.stats["method"])

    @property
    def rtol(self) -> float | None:
        """The relative tolerance (None for rk4)."""
        return self.stats.get("rtol")

    @property
    def atol(self):
        """The absolute tolerance per column (None for rk4)."""
        atol = self.stats.get("atol")
        return None if atol is None else np.asarray(atol, dtype=float)

    @property
    def n_steps(self) -> int:
        """Accepted steps."""
        return int(self.stats["n_steps"])

    @property
    def n_rhs(self) -> int:
        """Field evaluations."""
        return int(self.stats["n_rhs_evals"])

    @property
    def n_jac(self) -> int:
        """Jacobian evaluations (0 for the explicit methods)."""
        return int(self.stats.get("n_jac_evals") or 0)

    @property
    def can_stick(self) -> bool:
        """The model's static friction ``F(0, q)`` is finite."""
        return bool(self.params.model.can_stick)

    @property
    def complete(self) -> bool:
        """The run reached ``t_end`` (status ``ST_OK``)."""
        return self.status_code == ST_OK


#: merge_known_states copies slices of the samples between the extrema while there are fewer extrema than
#: this fraction of the samples (about 5 us a slice against 15 ns a row for a masked copy), else fills a mask
#: (measured, best of 30: f2 rk4's 361,155 samples and 71 extrema 1.3 ms by slices, 5.7 ms masked; 3,000
#: samples and 232 extrema 1.33 ms by slices, 0.09 ms masked)
_SLICES_PER_SAMPLE = 1 / 300


def merge_known_states(t: np.ndarray, y: np.ndarray, t_ext: np.ndarray, y_ext: np.ndarray) \
        -> tuple[np.ndarray, np.ndarray]:
    """The samples ``(t, y)`` and the located extrema ``(t_ext, y_ext)`` (each in time order) merged in time
    order, a sample before an extremum at the same time (as a stable sort of both): each extremum's row is
    its insertion point among the samples plus the extrema before it, the samples fill the rows between."""
    if not t_ext.size:
        return t, y
    cuts = np.searchsorted(t, t_ext, side="right")
    if t_ext.size < _SLICES_PER_SAMPLE * t.size:
        rows = np.arange(1, t_ext.size)

        def merged(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            parts: list = [None] * (2 * t_ext.size + 1)
            parts[::2], parts[1::2] = np.split(a, cuts), np.split(b, rows)
            return np.concatenate(parts)
        return merged(t, t_ext), merged(y, y_ext)
    at = cuts + np.arange(t_ext.size)
    sample = np.ones(t.size + t_ext.size, dtype=bool)
    sample[at] = False
    T = np.empty(sample.size, dtype=np.result_type(t, t_ext))
    Y = np.empty((sample.size, *y.shape[1:]), dtype=np.result_type(y, y_ext))
    T[sample], T[at] = t, t_ext
    Y[sample], Y[at] = y, y_ext
    return T, Y
