"""What the integrators return: :class:`SimResult`, :class:`IntegrationError` and the status of a run.

A run ends with one of the status codes of :mod:`granfric.simulation.codes`;
:func:`status_message` turns a code into the sentence stored in
:attr:`SimResult.status` (the table :data:`~granfric.simulation.codes.STATUS_MESSAGES`
is the only place where these words are written).
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from granfric.model.errors import GranfricError
from granfric.model.params import Params
from granfric.simulation.codes import EVENTS_PER_STEP, ST_OK, STATUS_MESSAGES

__all__ = ["IntegrationError", "ItemAccess", "SimResult", "status_message"]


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


@dataclass(frozen=True, eq=False)
class SimResult:
    """Trajectory and diagnostics of :func:`granfric.simulate` (SI units).

    Attributes
    ----------
    t, s, x, spring_force, v, z : ndarray
        Time (s), spring stretch s = X(t) - x (m), slider position x (m, with
        the drive at X(0) = 0), spring force ``k s`` (N), slider velocity (m/s),
        dilatancy z (m).  Transition points are included (both for stick and
        slip) unless explicit output times were requested.
    stuck : ndarray of bool
        True where the slider is at rest (stuck or held) on the interval that
        starts at that sample.
    transitions : list of (t, kind)
        kind is ``"stick"``, ``"slip"`` or ``"hold"`` (start of the held phase).
    stats : dict
        n_steps, n_rhs_evals, n_rejected (None for implicit methods: scipy does
        not report it), n_events, method, wall_time, plus the method choice
        (``auto_reason``, ``stiffness_ratio``), ``dt`` (rk4), the tolerances
        ``rtol`` and ``atol`` (per component ``(s, v, z)``; adaptive methods),
        event residuals (``event_residual_v_max`` in m/s, ``event_residual_g_max`` in N).
    status : str
        ``"success"`` or a message (e.g. max_steps reached); a non-finite state
        raises :class:`IntegrationError` instead.
    params : Params
    status_code : int
        The status as a code of :mod:`granfric.simulation.codes` (``ST_OK`` on success).
    extrema : Extrema or None
        Located extrema of s, v, z and the states at phase boundaries
        (:class:`granfric.simulation.contract.Extrema`); the summaries read
        their extreme values from here and from the samples.
    model : Model or None
        The model integrated (None: the default, LZH2000).
    warnings : tuple of str
        What the run noticed and went on with (e.g. a state outside the
        model's range with ``on_range="warn"``); carried into the summaries.
    """

    t: np.ndarray
    s: np.ndarray
    x: np.ndarray
    spring_force: np.ndarray
    v: np.ndarray
    z: np.ndarray
    stuck: np.ndarray
    transitions: list
    stats: dict
    status: str
    params: Params
    status_code: int = ST_OK
    extrema: Any = None
    model: Any = None
    warnings: tuple = ()

    @property
    def complete(self) -> bool:
        """The run reached ``t_end`` (status ``ST_OK``)."""
        return self.status_code == ST_OK
