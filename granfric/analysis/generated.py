r"""Numeric functions generated once from the sympy derivation, cached as plain Python modules.

Each derived expression of :func:`granfric.model.derivation.derive` (and what
the Hopf analysis needs at a point: the fixed point and the derivative tensors
of the field) is printed by ``sympy.lambdify(..., cse=True)`` into the source of
a Python module of plain numpy functions, with a generated docstring (argument
order, units, the paper's equation number).  The module is written once under
the derivation cache directory (:func:`granfric.model.cache.cache_dir`, here
:func:`cache_dir`), named after :func:`granfric.model.cache.fingerprint` of the
model and of the generator, and imported by later processes: a warm process
imports numpy, not sympy.  With the cache off (``GRANFRIC_CACHE_DIR=off``) the
same source is generated and executed in memory.  The function bodies are
the ones ``lambdify`` prints at run time (with numpy names qualified), so the
results are identical to the bit.

Module kinds, one module per model variant (``inertia``, ``stress_coupled``):

``checkers``
    one function per derived quantity, named as in the derivation (``k_star``,
    ``omega_sq``, ``jacobian``, ...), arguments the parameters in the order of
    :data:`granfric.PARAM_INFO`;
``hopf``
    inertial: ``fixed_point`` (``[s_c, v_c, z_c]``, Eq. 8) and ``forms`` (the
    derivatives of the field up to order :data:`HOPF_ORDER` at the symmetric
    multi-indices, see :class:`granfric.analysis.lyapunov.NumericForms`);
    quasi-static (``stress_coupled=False`` only): ``k_star`` (Eq. 10), ``det``
    (``det J``, the squared Hopf frequency at ``k = k*``) and ``fixed_point``
    (``[s_c, z_c]``), printed without common-subexpression elimination.

The built-in models' modules are shipped with the package (:data:`SHIPPED`,
the same text under the same key), so a first process on an empty cache
copies them instead of deriving them; ``make derived`` writes them again after
an edit of the model files or of the generator (a test fails until it has).

The key needs no sympy: :func:`granfric.model.cache.fingerprint` hashes the
sources of :data:`granfric.model.cache.FINGERPRINT_MODULES` and reads sympy's
version from the package metadata; the generator's own sources
(:data:`GENERATOR_MODULES`) are hashed into it, so an edit to the model or to
the generator misses every file and regenerates.

Modules of any model (:func:`model_module`, keyed on the text of the model's
file, :func:`model_identity`, with :data:`MODEL_SOURCE_MODULES` and sympy's
version; values that know their built-in model file read its text without
parsing it, :attr:`~granfric.model.values.ModelParams.model_text`, so a warm
process needs no sympy),
printed from :mod:`granfric.model.linear` and the model's field for
:mod:`granfric.analysis.hopf`:

numpy parts (:func:`point_source`, :data:`MODEL_PARTS`), each derived only
when asked for (a run that needs steady sliding derives no k*):

``steady``
    steady sliding in closed form where sympy solved it (``steady``), the
    steady-sliding equations with their Jacobian and k-derivative and the
    declared ranges (the numeric route), the friction; constants name the
    model, its state, units, reference, and why there is no steady sliding
    (``STEADY_ERROR``);
``friction``
    ``F_c`` and ``dFc_dV`` where steady sliding has a closed form;
``linear<i>`` (1 with inertia, 0 quasi-static)
    the Jacobian at steady sliding ``jacobian``, the k* roots ``k_roots``,
    ``dJ/dk`` and ``dJ/dy`` before substitution ``k_derivatives``;
``forms<i>``
    the derivatives of the field to order :data:`HOPF_ORDER` ``forms``, or
    ``QS_ERROR`` when the quasi-static field has no explicit velocity;
``balls<i>-<order>`` (:func:`ball_source`)
    arb: the nonzero derivatives of the exact field (``forms``, layout
    ``FORMS_INDEX``) and, where closed forms exist, ``k_roots`` and ``steady``.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import inspect
import json
import re
import types
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from granfric.model import cache as model_cache
from granfric.model.errors import ModelError
from granfric.model.params import PARAM_INFO
from granfric.model.values import ModelParams

__all__ = ["GENERATOR_MODULES", "HOPF_ORDER", "KINDS", "MODEL_PARTS", "MODEL_SOURCE_MODULES", "QUANTITIES",
           "SHIPPED", "ball_function", "ball_source", "cache_dir", "clear_memory", "function_doc", "model_identity",
           "model_module", "module", "module_path", "module_text", "numpy_function", "point_source", "shipped_text",
           "source"]

#: module kinds (see the module docstring)
KINDS = ("checkers", "hopf")
#: modules whose source decides the generated text or its layout (besides the model's)
GENERATOR_MODULES = ("granfric.analysis.generated", "granfric.analysis.normal_form", "granfric.analysis.lyapunov")
#: highest derivative order of the field in the ``hopf`` modules (l1 needs A, B, C)
HOPF_ORDER = 3
#: subdirectory of the cache directory holding the generated modules
SUBDIR = "generated"
#: the generated modules of the built-in models, shipped with the package as ``<stem>.pygen`` files
#: (``make derived``, ``tools/ship_derived.py``): a process that misses a module in its cache copies the
#: shipped text of the same key instead of deriving it, so a first command on an empty cache needs no sympy
SHIPPED = Path(__file__).resolve().parent / "derived"

#: derived quantity -> (what it is, unit, where in the paper); see :mod:`granfric.model.derivation`
QUANTITIES: dict[str, tuple[str, str, str]] = {
    "fp_s": ("spring stretch s_c at the fixed point", "m", "Eq. 8"),
    "fp_v": ("slider velocity v_c at the fixed point", "m/s", "Eq. 8"),
    "fp_z": ("dilatancy z_c at the fixed point", "m", "Eq. 8"),
    "fp_l": ("the paper's l_c = s_c - F_d/k", "m", "Eq. 8"),
    "jacobian": ("Jacobian of the sliding field at the fixed point, nested list of rows", "SI", "Eqs. 1-3"),
    "charpoly": ("monic characteristic polynomial, coefficients from the highest power", "SI", "Sec. IV"),
    "routh_hurwitz": ("Routh-Hurwitz conditions, all > 0 iff the fixed point is stable", "SI", "Sec. IV"),
    "hopf_condition": ("expression vanishing on the Hopf surface (a2 a1 - a0, or the trace)", "SI", "Sec. IV"),
    "k_star": ("critical stiffness k*", "N/m", "Eq. 9 inertial, Eq. 10 quasi-static"),
    "omega_sq": ("squared Hopf angular frequency at k = k*", "rad^2/s^2", "Sec. IV"),
    "crossing_speed": ("transversality d Re(lambda)/dk at k = k*", "1/s per N/m", "Sec. IV"),
    "third_eigenvalue": ("real eigenvalue at k = k*", "1/s", "Sec. IV A"),
    "F_c": ("steady-sliding friction F_c(V)", "N", "Eq. 11"),
    "dFc_dV": ("slope dF_c/dV", "kg/s", "Eq. 12, corrected"),
}

_memory: dict[tuple[str, bool, bool], types.ModuleType] = {}


def cache_dir() -> Path | None:
    """:func:`granfric.model.cache.cache_dir` (None when the cache is off)."""
    return model_cache.cache_dir()


def _variant(inertia: bool, stress_coupled: bool) -> str:
    return f"inertia{int(bool(inertia))}-A{int(bool(stress_coupled))}"


def _check(kind: str, inertia: bool, stress_coupled: bool) -> None:
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "hopf" and not inertia and stress_coupled:
        raise ValueError("the quasi-static hopf module exists for stress_coupled=False only")


def module(kind: str, inertia: bool = True, stress_coupled: bool = False) -> types.ModuleType:
    """The generated module ``kind`` of one model variant, memoised in the process.

    Parameters
    ----------
    kind : {'checkers', 'hopf'}
        See the module docstring.
    inertia, stress_coupled : bool
        The model variant (``m > 0``; the ``A F_ext`` term of Eq. 7).
    """
    _check(kind, inertia, stress_coupled)
    mkey = (kind, bool(inertia), bool(stress_coupled))
    if mkey not in _memory:
        _memory[mkey] = _load(kind, bool(inertia), bool(stress_coupled), cache_dir())
    return _memory[mkey]


def clear_memory() -> None:
    """Forget the modules loaded in this process (the files stay)."""
    _memory.clear()
    _model_memory.clear()
    _handle_memory.clear()
    _model_key_base.cache_clear()


def module_path(kind: str, inertia: bool, stress_coupled: bool, directory: Path, key: str) -> Path:
    """File of the generated module for a cache directory and a key."""
    return directory / SUBDIR / f"{kind}-{_variant(inertia, stress_coupled)}-{key}.py"


def _load(kind: str, inertia: bool, stress_coupled: bool, directory: Path | None) -> types.ModuleType:
    """From the cache directory when a valid file exists, else generated (and written when possible)."""
    return _load_text(f"{kind}-{_variant(inertia, stress_coupled)}-{_key()}", directory,
                      lambda: source(kind, inertia, stress_coupled))


def shipped_text(stem: str) -> str | None:
    """The shipped text of the module ``stem`` (:data:`SHIPPED`), or None where none is shipped."""
    path = SHIPPED / f"{stem}.pygen"
    return path.read_text(encoding="utf-8") if path.is_file() else None


def _load_text(stem: str, directory: Path | None, make: Callable[[], str]) -> types.ModuleType:
    """The module ``SUBDIR/stem.py`` of ``directory`` when it imports, else the shipped text of the same key
    (:func:`shipped_text`) or ``make()``, written there and imported (executed in memory when ``directory`` is
    None or cannot be written)."""
    name = "granfric._generated." + re.sub(r"\W", "_", stem)
    if directory is None:
        return _from_source(name, shipped_text(stem) or make())
    path = directory / SUBDIR / f"{stem}.py"
    if path.exists():
        try:
            return _import_file(name, path)
        except Exception:  # an unreadable or foreign file is regenerated
            pass
    text = shipped_text(stem) or make()
    try:
        from granfric._io import atomic_write
        atomic_write(path, text)
        return _import_file(name, path)
    except OSError:  # read-only cache directory: the cache is an optimisation only
        return _from_source(name, text)


def _import_file(name: str, path: Path) -> types.ModuleType:
    """Import the file, its bytecode written beside it first (even under ``PYTHONDONTWRITEBYTECODE``: the
    generated modules are large and a warm process should not compile them again)."""
    import py_compile
    if not Path(importlib.util.cache_from_source(str(path))).exists():
        # on failure the import below compiles it (and reports a bad file)
        with contextlib.suppress(OSError, py_compile.PyCompileError):
            py_compile.compile(str(path), doraise=True)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _from_source(name: str, text: str) -> types.ModuleType:
    """The module executed from ``text`` in memory (cache off or not writable)."""
    mod = types.ModuleType(name)
    mod.__file__ = f"<{name}>"
    exec(compile(text, mod.__file__, "exec"), mod.__dict__)  # the generator's own output
    return mod


# ---------------------------------------------------------------------------
# the key: fingerprint() of the model and the generator
# ---------------------------------------------------------------------------
def _digest(modname: str) -> str | None:
    spec = importlib.util.find_spec(modname)
    if spec is None or not spec.origin:
        return None
    return hashlib.sha256(Path(spec.origin).read_bytes()).hexdigest()


def _key() -> str:
    """``fingerprint(extra)`` of the model, with the digests of the generator's sources as ``extra``."""
    generator = {m: _digest(m) for m in GENERATOR_MODULES}
    return model_cache.fingerprint(extra=json.dumps(generator, sort_keys=True))


# ---------------------------------------------------------------------------
# source generation (sympy)
# ---------------------------------------------------------------------------
def source(kind: str, inertia: bool = True, stress_coupled: bool = False) -> str:
    """The text of the generated module ``kind`` for one model variant (derives with sympy)."""
    _check(kind, inertia, stress_coupled)
    entries, constants = (_checker_entries if kind == "checkers" else _hopf_entries)(inertia, stress_coupled)
    model = f"{'inertial' if inertia else 'quasi-static'} model{', stress-coupled (Eq. 7)' if stress_coupled else ''}"
    head = [
        f'"""{kind} of granfric, {model}: plain numpy functions generated from the sympy derivation.',
        "",
        "Written by granfric.analysis.generated (sympy.lambdify with common-subexpression elimination);",
        "regenerated when the model or the generator changes.  Arguments and units are SI.",
        '"""',
        "import numpy",
        "",
        f"FINGERPRINT = {model_cache.fingerprint()!r}",
        f"NAMES = {tuple(e[0] for e in entries)!r}",
    ]
    head += [f"{name} = {value!r}" for name, value in constants.items()]
    return _renumber_dummies("\n".join(head) + "\n\n\n" + "\n\n".join(_function_text(*e) for e in entries))


def _printer():
    from sympy.printing.numpy import NumPyPrinter
    return NumPyPrinter({"fully_qualified_modules": True, "inline": True, "allow_unknown_functions": True,
                         "user_functions": {}})


def _function_text(name: str, args: tuple, expr, cse: bool, doc: str, printer=None) -> str:
    """``def name(args):`` with docstring ``doc`` and the body ``sympy.lambdify`` prints for ``expr``."""
    import sympy as sp
    fn = sp.lambdify(args, expr, modules="numpy", cse=cse, printer=printer or _printer())
    return _with_doc(inspect.getsource(fn), "_lambdifygenerated", name, doc)


def _with_doc(text: str, printed: str, name: str, doc: str) -> str:
    """The function text ``def printed(...)`` renamed ``name``, with the docstring ``doc``."""
    lines = text.splitlines()
    if not lines[0].startswith(f"def {printed}("):  # pragma: no cover - sympy's printed form
        raise RuntimeError(f"unexpected lambdify source for {name}: {lines[0]!r}")
    body = doc.replace("\\", "\\\\").replace('"""', '\\"\\"\\"')
    return "\n".join([lines[0].replace(printed, name, 1), f'    """{body}\n    """'] + lines[1:]) + "\n"


_PARAM_NAMES = ", ".join(PARAM_INFO)
_PARAM_UNITS = ", ".join(f"{n} [{PARAM_INFO[n][0]}]" for n in PARAM_INFO)


def _doc(name: str, title: str, unit: str, where: str, expr_text: str | None = None,
         args: tuple[str, str] = (_PARAM_NAMES, _PARAM_UNITS)) -> str:
    """Numpydoc text: what the function returns, from where in the paper, its arguments and units."""
    lines = [f"{title[0].upper()}{title[1:]} ({where}), {unit}.", "",
             "Parameters", "----------", f"{args[0]} : float or ndarray", f"    SI, broadcast together: {args[1]}.",
             "", "Returns", "-------", f"{name} : float, ndarray or a (nested) sequence of them", f"    {unit}."]
    if expr_text is not None:
        lines += ["", "Notes", "-----", f"Expression: ``{expr_text}``"]
    return "\n    ".join(lines)


def _checker_entries(inertia: bool, stress_coupled: bool):
    """(name, args, expression, cse, docstring) of every derived quantity of the variant."""
    import sympy as sp

    from granfric.model.derivation import derive
    from granfric.model.equations import PARAM_SYMBOLS
    entries = []
    for name, expr in derive(inertia, stress_coupled).items():
        if isinstance(expr, sp.MatrixBase):
            expr = expr.tolist()
        what, unit, where = QUANTITIES.get(name, (name, "SI", "granfric.model.derivation"))
        if name == "k_star":
            where = "Eq. 9" if inertia else "Eq. 10"
        entries.append((name, PARAM_SYMBOLS, expr, True, _doc(name, what, unit, where, str(expr))))
    return entries, {}


def _hopf_entries(inertia: bool, stress_coupled: bool):
    """(name, args, expression, cse, docstring) of what the Hopf analysis evaluates at a point."""
    from granfric.analysis.normal_form import symmetric_derivatives
    from granfric.model.derivation import derive
    from granfric.model.equations import PARAM_SYMBOLS, field, state_symbols
    d = derive(inertia, stress_coupled)
    if not inertia:
        return [
            ("k_star", PARAM_SYMBOLS, d["k_star"], False,
             _doc("k_star", "critical stiffness k*_qs", "N/m", "Eq. 10")),
            ("det", PARAM_SYMBOLS, d["charpoly"][-1], False,
             _doc("det", "det J of the quasi-static Jacobian, omega^2 at k = k*_qs", "1/s^2", "Sec. IV B")),
            ("fixed_point", PARAM_SYMBOLS, [d["fp_s"], d["fp_z"]], False,
             _doc("fixed_point", "[s_c, z_c]", "m", "Eq. 8")),
        ], {}
    st = state_symbols(True)
    exprs = symmetric_derivatives(list(field(True, stress_coupled)), st, HOPF_ORDER)
    args = (", ".join(map(str, st)) + ", " + _PARAM_NAMES, "s [m], v [m/s], z [m], " + _PARAM_UNITS)
    forms_doc = (f"derivatives d^k f_i/dx_j1..dx_jk of the field (ds/dt, dv/dt, dz/dt), k = 0..{HOPF_ORDER}, "
                 "j1 <= .. <= jk, flat in the order of granfric.analysis.lyapunov.multi_indices")
    return [
        ("fixed_point", PARAM_SYMBOLS, [d["fp_s"], d["fp_v"], d["fp_z"]], True,
         _doc("fixed_point", "[s_c, v_c, z_c]", "m, m/s, m", "Eq. 8")),
        ("forms", tuple(st) + tuple(PARAM_SYMBOLS), exprs, True,
         _doc("forms", forms_doc, "SI", "Eqs. 1-3", args=args)),
    ], {"FORMS_N": len(st), "FORMS_ORDER": HOPF_ORDER}


# ---------------------------------------------------------------------------
# the modules of any model, keyed on the model's text
# ---------------------------------------------------------------------------
#: modules whose source decides how a model's text becomes the printed expressions (besides the builder's own)
MODEL_SOURCE_MODULES = ("granfric.model.catalog", "granfric.model.expr", "granfric.model.spec",
                        "granfric.model.spec_check", "granfric.model.linear", "granfric.analysis.generated",
                        "granfric.analysis.normal_form", "granfric.analysis.lyapunov", "granfric.analysis.balls")

_model_memory: dict[tuple[str, str, str], types.ModuleType] = {}
#: the same modules by ((name, text) of the values' model file, or the model object, kind): the lookup of
#: every call
_handle_memory: dict[tuple[object, str], types.ModuleType] = {}


@cache
def _python_model_text(model) -> str:
    """What identifies a model built in Python (no file): its equations' digest, name, reference and units."""
    from granfric.model.linear import model_digest
    units = [(q.name, q.unit) for q in model.all_parameters]
    return repr((model.name, model.reference, units, tuple(model.state), model_digest(model)))


def _file_identity(p) -> tuple[str, str] | None:
    """``(name, text)`` of the model file of the values ``p`` as the values give it
    (:attr:`~granfric.model.values.ModelParams.model_text`: values that know their built-in file read it without
    loading the model, so without sympy), or None for a model that is not ``p``'s or was built in Python."""
    if isinstance(p, ModelParams):
        text = p.model_text
        if text:
            return p.model_name, text
    return None


def model_identity(p) -> tuple[str, str]:
    """``(name, text)`` of the model of the values ``p`` (or of the model ``p``): the text of its file, or
    :func:`_python_model_text` for a model built in Python."""
    got = _file_identity(p)
    if got is not None:
        return got
    model = _model_of(p)
    return model.name, model.source or _python_model_text(model)


def _model_of(p):
    """The model of the values ``p``, or ``p`` itself when it is a model."""
    return p.model if isinstance(p, ModelParams) else p


@cache
def _model_key_base(sources: tuple[str, ...]) -> str:
    """:func:`granfric.model.cache.fingerprint` with the digests of the generator's and ``sources``' modules."""
    digests = {m: _digest(m) for m in (*MODEL_SOURCE_MODULES, *sources)}
    return model_cache.fingerprint(extra=json.dumps(digests, sort_keys=True))


def model_module(p, kind: str, build: Callable[[Any], str], sources: Sequence[str] = ()) -> types.ModuleType:
    """The generated module ``kind`` of the model of ``p``, memoised in the process.

    Parameters
    ----------
    p : ModelParams or Model
        Values of the model (only the model matters), or the model.
    kind : str
        Names the module among the model's (part of the file name).
    build : callable
        ``build(model)`` returns the module's text (:func:`module_text`); called only when no cached file
        of the same key exists, so a warm process derives nothing.
    sources : sequence of str
        Modules besides :data:`MODEL_SOURCE_MODULES` whose source decides what ``build`` prints (their
        digests join the key with the model's text, :data:`MODEL_SOURCE_MODULES` and sympy's version).
    """
    handle = (_file_identity(p) or _model_of(p), kind)
    got = _handle_memory.get(handle)
    if got is None:
        name, text = model_identity(p)
        mkey = (name, text, kind)
        if mkey not in _model_memory:
            key = hashlib.sha256(f"{_model_key_base(tuple(sources))}\n{kind}\n{text}".encode()).hexdigest()[:16]
            _model_memory[mkey] = _load_text(f"{name}-{kind}-{key}", cache_dir(), lambda: build(_model_of(p)))
        got = _handle_memory[handle] = _model_memory[mkey]
    return got


def module_text(title: str, constants: dict, functions: Sequence[str], balls: bool = False) -> str:
    """A generated module: docstring ``title``, the imports its functions use, ``constants``, ``functions``."""
    body = "\n\n".join(functions)
    imports = ["import numpy"] + [f"import {m}" for m in ("math", "scipy.special") if f"{m}." in body]
    if balls:
        imports.append("from granfric.analysis.balls import ARB as mpmath")
    head = [f'"""{title}', "", "Written by granfric.analysis.generated from the sympy derivation; regenerated when the",
            "model or the generator changes.  Arguments and values are SI.", '"""', *imports, ""]
    head += [f"{n} = {v!r}" for n, v in constants.items()]
    return _renumber_dummies("\n".join(head) + "\n\n\n" + body)


def _renumber_dummies(text: str) -> str:
    """``text`` with sympy's ``_Dummy_<n>`` names numbered 0, 1, ... in order of appearance: the numbers sympy
    gives depend on what the process did before, the text of a module should not."""
    numbers: dict[str, str] = {}
    return re.sub(r"_Dummy_(\d+)", lambda m: "_Dummy_" + numbers.setdefault(m.group(1), str(len(numbers))), text)


def numpy_function(name: str, args: Sequence, expr, doc: str, cse: bool = True) -> str:
    """``def name(args)`` evaluating ``expr`` with numpy and scipy.special (sympy's SciPy printer)."""
    from sympy.printing.numpy import SciPyPrinter
    printer = SciPyPrinter({"fully_qualified_modules": True, "inline": True, "allow_unknown_functions": True,
                            "user_functions": {}})
    return _function_text(name, tuple(args), expr, cse, doc, printer)


def ball_function(name: str, args: Sequence, exprs, doc: str) -> str:
    """``def name(args)`` evaluating ``exprs`` in arb balls (:func:`granfric.analysis.balls.ball_source`)."""
    from granfric.analysis.balls import ball_source
    return _with_doc(ball_source("_printed", args, exprs), "_printed", name, doc)


def function_doc(title: str, args: str, returns: str) -> str:
    """Numpydoc text of a generated function: what it returns, its arguments (SI)."""
    return "\n    ".join([title, "", "Parameters", "----------", f"{args}", "    SI values.", "", "Returns", "-------",
                          returns])


# ---------------------------------------------------------------------------
# what the Hopf analysis of any model evaluates (granfric.analysis.hopf)
# ---------------------------------------------------------------------------
def _names(model) -> dict[str, str]:
    """Argument texts of the generated functions' docstrings."""
    return dict(p=", ".join(model.parameter_names), y=", ".join(map(str, model.state_symbols(True))),
                u=", ".join(["s", *model.state]), x0=", ".join(map(str, model.state_symbols(False))))


def _steady_part(model) -> tuple[dict, list[str]]:
    """Steady sliding in closed form (where sympy solved it) and the steady-sliding equations with their
    derivatives (the numeric route, the implicit dk derivative), the friction and what names the model."""
    import sympy as sp

    from granfric.model.linear import steady_state
    F, D, n = numpy_function, function_doc, _names(model)
    S, P, Y = model.symbols, list(model.parameter_symbols), list(model.state_symbols(True))
    U = [S["s"], *(S[q] for q in model.state)]
    eqs = sp.Matrix([S["k"] * S["s"] - model.friction, *model.evolution]).subs(S["v"], S["V"])
    lo = [model.ranges[x][0] if x in model.ranges else -sp.oo for x in ["s", *model.state]]
    hi = [model.ranges[x][1] if x in model.ranges else sp.oo for x in ["s", *model.state]]
    uargs, yargs = f"u = [{n['u']}], p = [{n['p']}]", f"y = [{n['y']}], p = [{n['p']}]"
    consts = dict(NAME=model.name, PARAMETERS=model.parameter_names, STATE=tuple(model.state),
                  UNITS={q.name: q.unit for q in model.all_parameters}, CAN_STICK=bool(model.can_stick),
                  REFERENCE=model.reference, STEADY_ERROR=None)
    out = [F("steady_equations", [U, P], list(eqs), D("Steady sliding solves k s - F(V, q) = 0, G(V, q, s) = 0.",
                                                      uargs, "list of the residuals"), cse=False),
           F("steady_jacobian", [U, P], eqs.jacobian(U).tolist(), D("Jacobian of steady_equations in u.", uargs,
                                                                     "nested list, rows of the equations"), cse=False),
           F("steady_k_derivative", [U, P], list(eqs.diff(S["k"])), D("d steady_equations / dk.", uargs, "list"),
             cse=False),
           F("ranges", [P], [lo, hi], D(f"Declared ranges [lo, hi] of ({n['u']}).", f"p = [{n['p']}]",
                                       "two lists (infinite where undeclared)"), cse=False),
           F("friction", [Y, P], model.friction, D("The friction F(v, q), N.", yargs, "float"), cse=False)]
    try:
        steady = steady_state(model)
    except ModelError as exc:
        consts["STEADY_ERROR"] = str(exc)
        return consts, out
    if steady is not None:
        out.append(F("steady", P, [steady[x] for x in Y], D(f"Steady sliding [{n['y']}] in closed form.", n["p"],
                                                             "list"), cse=False))
    return consts, out


def _friction_part(model) -> tuple[dict, list[str]]:
    """F_c and dF_c/dV of steady sliding in closed form (none without one)."""
    from granfric.model.linear import steady_friction, steady_friction_slope
    F, D, n = numpy_function, function_doc, _names(model)
    P = list(model.parameter_symbols)
    Fc = steady_friction(model)
    if Fc is None:
        return {}, []
    return {}, [F("F_c", P, Fc, D("Steady-sliding friction F_c(V) = k s*, N.", n["p"], "float"), cse=False),
                F("dFc_dV", P, steady_friction_slope(model), D("Slope dF_c/dV, kg/s.", n["p"], "float"), cse=False)]


def _linear_part(model, inertia: bool) -> tuple[dict, list[str]]:
    """The Jacobian at steady sliding, its k* roots, and dJ/dk, dJ/dy before steady sliding is substituted."""
    from granfric.model.linear import linearize, raw_jacobian, steady_state
    F, D, n = numpy_function, function_doc, _names(model)
    P, Y = list(model.parameter_symbols), list(model.state_symbols(True))
    where = "with inertia, state (s, v, q...)" if inertia else "quasi-static, state (s, q...)"
    J = raw_jacobian(model, inertia)
    out = [F("k_derivatives", P + Y, [J.diff(model.symbols["k"]).tolist(), *(J.diff(x).tolist() for x in Y)],
             D(f"[dJ/dk, dJ/dy_j...] of the Jacobian before steady sliding is substituted ({where}).",
               f"{n['p']}, {n['y']}", "list of nested lists"), cse=False)]
    try:
        steady_state(model)
    except ModelError:              # the steady module says why
        return {}, out
    lin = linearize(model, inertia)
    out.append(F("jacobian", P + Y, lin.jacobian.tolist(),
                 D(f"Jacobian at steady sliding ({where}).", f"{n['p']}, {n['y']}", "nested list"), cse=False))
    if lin.k_star:
        out.append(F("k_roots", P, lin.k_star, D(f"Roots in k of the Hopf condition ({where}), N/m.", n["p"],
                                                 "list (complex where not real)"), cse=False))
    return {}, out


def _forms_part(model, inertia: bool) -> tuple[dict, list[str]]:
    """The derivatives of the field to order :data:`HOPF_ORDER`; ``QS_ERROR`` when the quasi-static field has
    no explicit velocity."""
    from granfric.analysis.normal_form import symmetric_derivatives
    try:
        field = model.field(inertia)
    except ModelError as exc:       # no explicit quasi-static velocity
        return {"QS_ERROR": str(exc)}, []
    X = list(model.state_symbols(inertia))
    where = "with inertia, state (s, v, q...)" if inertia else "quasi-static, state (s, q...)"
    doc = function_doc(f"Derivatives d^k f_i/dx_j1..dx_jk of the field ({where}), k = 0..{HOPF_ORDER}, j1 <= .. "
                       "<= jk, flat in the order of granfric.analysis.lyapunov.multi_indices.",
                       f"{', '.join(map(str, X))}, {_names(model)['p']}", "list")
    fn = numpy_function("forms", X + list(model.parameter_symbols),
                        symmetric_derivatives(list(field), tuple(X), HOPF_ORDER), doc, cse=True)
    return {"QS_ERROR": None, "FORMS_N": len(X)}, [fn]


#: the numpy modules of a model (see the module docstring)
MODEL_PARTS = ("steady", "friction", "linear1", "linear0", "forms1", "forms0")


def point_source(model, part: str) -> str:
    """The numpy module ``part`` (one of :data:`MODEL_PARTS`) of a model, derived only when asked for."""
    if part not in MODEL_PARTS:
        raise ValueError(f"part must be one of {', '.join(MODEL_PARTS)}, got {part!r}")
    if part in ("steady", "friction"):
        consts, fns = (_steady_part if part == "steady" else _friction_part)(model)
    else:
        consts, fns = (_linear_part if part.startswith("linear") else _forms_part)(model, part.endswith("1"))
    return module_text(f"{part} of model {model.name!r}: numpy functions of its derivation.", consts, fns)


def ball_source(model, inertia: bool, order: int) -> str:
    """The arb module of one variant: the nonzero derivatives of the exact field to ``order`` (``forms``), and
    where closed forms exist the k* roots (``k_roots``) and steady sliding (``steady``)."""
    from granfric.analysis.balls import forms_index, nonzero_derivatives
    from granfric.analysis.normal_form import _exact_field, symmetric_derivatives
    from granfric.model.linear import linearize, steady_state
    F, D, n = ball_function, function_doc, _names(model)
    P, X = list(model.parameter_symbols), list(model.state_symbols(inertia))
    exprs = symmetric_derivatives(_exact_field(model.field(inertia)), tuple(X), order)
    index, kept = nonzero_derivatives(exprs, len(X), order)
    xs = ", ".join(map(str, X))
    fns = [F("forms", X + P, kept, D(f"The derivatives of FORMS_INDEX of the field, orders 1..{order}, in balls.",
                                     f"{xs}, {n['p']} : arb", "list of arb"))]
    steady = steady_state(model)
    k_star = linearize(model, inertia).k_star if steady is not None else []
    if steady is not None and k_star:
        fns += [F("k_roots", P, _exact_field(k_star), D("Roots in k of the Hopf condition, N/m.",
                                                            f"{n['p']} : arb", "list of arb")),
                F("steady", P, _exact_field([steady[x] for x in X]), D(f"Steady sliding [{xs}].", f"{n['p']} : arb",
                                                                        "list of arb"))]
    consts = dict(FORMS_N=len(X), HOPF_ORDER=order, FORMS_INDEX=forms_index(index))
    return module_text(f"Ball (arb) functions of model {model.name!r}, "
                                 f"{'inertial' if inertia else 'quasi-static'}.", consts, fns, balls=True)
