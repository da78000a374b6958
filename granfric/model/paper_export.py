"""The paper's addition to the export of its model files (``lzh``, ``lzh-coupled``).

:func:`granfric.model.export.export` writes the closed forms any model file has
(:func:`granfric.model.export.closed_forms`); for the paper's model files it asks
:func:`addition` here for what only the paper has: the closed forms of its own
derivation (:func:`granfric.model.derivation.derive`) in its four variants, with
its equation numbers and notation (:mod:`granfric.model.paper_quantities`), the
dimensionless form of Eqs. (4)-(6) and the erratum of Eq. (12) with its
finite-difference check (:mod:`granfric.model.paper_tex`), and the numpy
functions of every derived quantity (:mod:`granfric.model.paper_py`).
"""
from __future__ import annotations

from functools import cache

import sympy as sp

from granfric.model.equations import TILDE_STATE, dimensionless_field, state_symbols
from granfric.model.linear import model_digest
from granfric.model.paper import ERRATA
from granfric.model.paper_py import doc, function_name, functions, head
from granfric.model.paper_quantities import ARGUMENTS, QUANTITIES, VARIANTS, Variant, reference, unit_of
from granfric.model.paper_tex import fd_check_eq12, sections
from granfric.model.params import paper_model
from granfric.model.spec import Model
from granfric.model.texlayout import tex

__all__ = ["PaperAddition", "addition"]


def _as_text(value, fmt):
    """``fmt`` applied to a scalar, element-wise to a tuple (list) and a matrix (nested list)."""
    if isinstance(value, sp.MatrixBase):
        return [[fmt(e) for e in row] for row in value.tolist()]
    if isinstance(value, (tuple, list)):
        return [fmt(e) for e in value]
    return fmt(value)


def _quantity_json(name: str, var: Variant, value) -> dict:
    kind, number = reference(name, var)
    return {"description": QUANTITIES[name].description, "symbol": QUANTITIES[name].symbol,
            "unit": unit_of(name, var), "equation": f"Eq. ({number})" if kind == "printed" else None,
            "reference": kind if number is None else f"{kind}: Eq. ({number})",
            "python": function_name(name, var), "sympy": _as_text(value, str), "latex": _as_text(value, tex)}


class PaperAddition:
    """The paper's part of the export (:class:`granfric.model.export.Addition`)."""

    key = "paper"

    def json(self) -> dict:
        """Arguments with units, errata and their check, the dimensionless form, every variant's quantities."""
        dimensionless = {"equation": "Eqs. (4)-(6)", "state": [str(s) for s in TILDE_STATE],
                         "sympy": [str(e) for e in dimensionless_field(False)],
                         "latex": [tex(e) for e in dimensionless_field(False)]}
        out: dict = {"reference": "Lacombe, Zapperi & Herrmann, Eur. Phys. J. E 2, 181 (2000)",
                     "arguments": [name for name, _ in ARGUMENTS], "units": dict(ARGUMENTS),
                     "errata": ERRATA, "erratum_checks": {"Eq. (12)": fd_check_eq12("dry")},
                     "dimensionless": dimensionless, "variants": {}}
        for var in VARIANTS:
            quantities = {name: _quantity_json(name, var, value) for name, value in var.derivation().items()}
            out["variants"][var.key] = {"title": var.title, "inertia": var.inertia,
                                        "stress_coupled": var.stress_coupled,
                                        "state": [str(s) for s in state_symbols(var.inertia)],
                                        "quantities": quantities}
        return out

    def latex(self) -> list[str]:
        return sections()

    def python_doc(self) -> list[str]:
        return doc()

    def python_head(self) -> list[str]:
        return head()

    def python_names(self) -> list[str]:
        return functions()[0]

    def python_body(self) -> list[str]:
        return functions()[1]


@cache
def _paper_digests() -> frozenset[str]:
    return frozenset(model_digest(paper_model(coupled)) for coupled in (False, True))


def addition(model: Model) -> PaperAddition | None:
    """The paper's addition for a model with the equations, parameters and ranges of one of its model files."""
    return PaperAddition() if model_digest(model) in _paper_digests() else None
