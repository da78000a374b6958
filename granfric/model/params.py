"""Model parameters (SI units) and the paper's parameter sets.

All quantities are SI: kg, m, s, N.  The parameters of the model of
Lacombe, Zapperi & Herrmann (2000), Eqs. (1)-(3) and (7):

======  ==========  ===================================================
name    unit        meaning
======  ==========  ===================================================
nu      kg/s        velocity-weakening coefficient (Eq. 2)
eta     s           recompaction time (Eq. 3)
m       kg          slider mass; ``m = 0`` selects the quasi-static limit
R       m           dilatancy length scale (Eqs. 2, 3)
z_m     m           maximal dilatancy (fully dilated layer)
beta    N           static strengthening with compaction (Eq. 2)
k       N/m         spring stiffness
V       m/s         drive velocity
F_d     N           friction of the fully dilated layer (Eq. 2)
A       m/N         stress coupling of dilatancy (Eq. 7); ``A = 0`` is off
======  ==========  ===================================================

``F_d`` is not given in the paper.  It only shifts the spring force: with the
paper's variable ``l = V t - x - F_d / k`` the dynamics does not depend on it
(except through the ``A F_ext`` term of Eq. 7).  The presets use ``F_d = 0``.
"""
from __future__ import annotations

import math
from dataclasses import FrozenInstanceError
from functools import cache
from pathlib import Path

from granfric.model.errors import ParameterError
from granfric.model.values import ModelParams

__all__ = ["PARAM_INFO", "PRESETS", "ParameterError", "Params", "paper_model", "paper_model_name", "preset"]


#: name -> (unit, lower bound, bound inclusive?, description)
PARAM_INFO: dict[str, tuple[str, float, bool, str]] = {
    "nu": ("kg/s", 0.0, False, "velocity-weakening coefficient"),
    "eta": ("s", 0.0, False, "recompaction time"),
    "m": ("kg", 0.0, True, "slider mass (0 = quasi-static)"),
    "R": ("m", 0.0, False, "dilatancy length scale"),
    "z_m": ("m", 0.0, False, "maximal dilatancy"),
    "beta": ("N", 0.0, True, "compaction strengthening"),
    "k": ("N/m", 0.0, False, "spring stiffness"),
    "V": ("m/s", 0.0, False, "drive velocity"),
    "F_d": ("N", 0.0, True, "dilated-layer friction"),
    "A": ("m/N", 0.0, True, "stress coupling of dilatancy (0 = off)"),
}


@cache
def paper_model(coupled: bool):
    """The model file of the paper's equations: ``lzh`` (Eqs. 1-3), or ``lzh-coupled`` (Eqs. 1, 2, 7)."""
    from granfric.model.catalog import load_model

    return load_model(paper_model_name(coupled))


@cache
def _builtin_text(name: str) -> str:
    """The text of the built-in model file ``granfric/model/models/NAME.toml``, not parsed."""
    return (Path(__file__).with_name("models") / f"{name}.toml").read_text()


def paper_model_name(coupled: bool) -> str:
    """The name of :func:`paper_model`, known without loading the file (which needs sympy)."""
    return "lzh-coupled" if coupled else "lzh"


def model_parameter_names(coupled: bool) -> tuple[str, ...]:
    """The parameter names of :func:`paper_model` in its order (the file's own, then ``m``, ``k``, ``V``),
    known without loading the file (which needs sympy); ``tests/model/test_params.py`` checks them against it."""
    return ("nu", "eta", "R", "z_m", "beta", "F_d") + (("A",) if coupled else ()) + ("m", "k", "V")


def _checked(name: str, raw: object) -> float:
    unit, lo, inclusive, _desc = PARAM_INFO[name]
    try:
        val = float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"parameter {name!r} must be a real number in {unit}, got {raw!r}") from None
    if not math.isfinite(val):
        raise ParameterError(f"parameter {name!r} must be finite, got {val!r} {unit}")
    if not (val >= lo if inclusive else val > lo):
        rel = ">=" if inclusive else ">"
        raise ParameterError(f"parameter {name!r} = {val!r} {unit} is not physical: need {name} {rel} {lo:g}")
    return val


class Params(ModelParams):
    """The paper's parameters (SI units, validated on construction): values of its model file.

    See the module docstring for units.  ``m = 0`` means quasi-static (no
    inertia); ``A = 0`` switches off the stress-coupled dilatancy of Eq. (7).
    A ``Params`` is the :class:`~granfric.model.values.ModelParams` of the model
    file ``lzh`` (``A = 0``) or ``lzh-coupled`` (``A != 0``), :attr:`model`, so
    every function of a model file takes it.  As a mapping it holds that file's
    parameters (``lzh`` has no ``A``); :meth:`as_dict` lists all ten of
    :data:`PARAM_INFO`, in its order.
    """

    _paper: dict[str, float]

    def __init__(self, nu: float, eta: float, m: float, R: float, z_m: float, beta: float, k: float, V: float,
                 F_d: float = 0.0, A: float = 0.0) -> None:
        raw = (nu, eta, m, R, z_m, beta, k, V, F_d, A)
        paper = {name: _checked(name, val) for name, val in zip(PARAM_INFO, raw)}
        object.__setattr__(self, "_paper", paper)

    def __reduce__(self):
        return (Params, tuple(self._paper.values()))

    @property
    def model(self):
        """The model file these values belong to (:func:`paper_model`)."""
        return paper_model(self._paper["A"] != 0.0)

    @property
    def _values(self) -> dict[str, float]:  # type: ignore[override]
        got = self.__dict__.get("_model_values")
        if got is None:
            got = {name: self._paper[name] for name in model_parameter_names(self._paper["A"] != 0.0)}
            object.__setattr__(self, "_model_values", got)
        return got

    def __getattr__(self, name: str) -> float:
        try:
            return self.__dict__["_paper"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}: Params are read-only (use replace({name}=...))")

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Params):
            return self._paper == other._paper
        return super().__eq__(other)

    def __hash__(self) -> int:  # ModelParams' hash, without loading the model file
        return hash((paper_model_name(self.stress_coupled), tuple(self._values.items())))

    @property
    def model_name(self) -> str:
        """The name of :attr:`model` (:func:`paper_model_name`), without loading the file."""
        return paper_model_name(self.stress_coupled)

    @property
    def model_text(self) -> str:
        """The text of the model file of :attr:`model`, read without parsing it (without sympy)."""
        return _builtin_text(self.model_name)

    def __repr__(self) -> str:
        return "Params(" + ", ".join(f"{n}={v!r}" for n, v in self._paper.items()) + ")"

    # -- convenience -------------------------------------------------------
    @property
    def quasistatic(self) -> bool:
        """True when ``m == 0`` (no inertia term)."""
        return self.m == 0.0

    @property
    def stress_coupled(self) -> bool:
        """True when the ``A F_ext`` term of Eq. (7) is on."""
        return self.A != 0.0

    def replace(self, **changes: float) -> Params:
        """Return a copy with some parameters changed (validated).

        Raises
        ------
        ParameterError
            For an unknown name (the valid names are listed) or a bad value.
        """
        unknown = sorted(set(changes) - set(PARAM_INFO))
        if unknown:
            raise ParameterError(
                f"unknown parameter {unknown[0]!r}; valid parameters: {', '.join(PARAM_INFO)}"
            )
        return Params(**{**self._paper, **changes})

    def as_dict(self) -> dict[str, float]:
        """Parameters as a plain ``{name: value}`` dict (SI)."""
        return dict(self._paper)

    def dimensionless(self) -> dict[str, float]:
        """Dimensionless groups of Sec. II (tilde variables)."""
        k, nu, R = self.k, self.nu, self.R
        return {
            "eta": self.eta * k / nu,
            "z_m": self.z_m / R,
            "m": self.m * k / nu**2,
            "V": self.V * nu / (R * k),
            "F_d": self.F_d / (R * k),
            "beta": self.beta / (R * k),
            "A": self.A * k,  # A F_ext / R with F_ext = k R s~  ->  A~ = A k
        }


def _dry(m: float) -> Params:
    nu, eta, R = 90.0, 0.1, 8e-6
    return Params(nu=nu, eta=eta, m=m, R=R, z_m=8e-6, beta=3 * nu * R / eta, k=135.0, V=110e-6)


def _wet() -> Params:
    nu, eta, R = 1e4, 100.0, 100e-6
    return Params(nu=nu, eta=eta, m=10e-3, R=R, z_m=10e-6, beta=15 * nu * R / eta, k=110.0, V=0.2e-6)


def _relax() -> Params:
    nu, eta, R = 1e4, 30.0, 59e-6
    return Params(
        nu=nu, eta=eta, m=14.5e-3, R=R, z_m=6e-6, beta=0.01 * nu * R / eta,
        k=189.5, V=28.35e-6, A=0.137e-6,
    )


#: name -> (Params, source in the paper)
PRESETS: dict[str, tuple[Params, str]] = {
    "dry": (_dry(10e-3), "dry granular media, captions of fig:f2-fig:f7 (m = 10 g, k = 135 N/m, V = 110 um/s)"),
    "dry_fit": (_dry(11.3e-3), "dry set fitted to experiment, captions of fig:f1 and fig:f12 (m = 11.3 g)"),
    "wet": (_wet(), "wet granular media, captions of fig:f8, fig:f10, fig:f11 (k = 110 N/m, V = 0.2 um/s)"),
    "relax": (_relax(), "stress-coupled dilatancy Eq. (7), caption of fig:frelax"),
}


def preset(name: str, **overrides: float) -> Params:
    """Return the named parameter set, optionally with overrides (SI).

    Parameters
    ----------
    name : {'dry', 'dry_fit', 'wet', 'relax'}
        Preset name (see :data:`PRESETS` for the source of each in the paper).
    **overrides
        Parameter values replacing the preset's, in SI units.
    """
    try:
        base = PRESETS[name][0]
    except KeyError:
        raise ParameterError(f"unknown preset {name!r}; valid presets: {', '.join(PRESETS)}") from None
    return base.replace(**overrides) if overrides else base
