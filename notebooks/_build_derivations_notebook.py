#!/usr/bin/env python3
"""Build notebooks/derivations.ipynb (run: python notebooks/_build_derivations_notebook.py).

The notebook is generated so that its source is reviewable here; it is executed
by the tests (tests/report/test_notebooks.py) and by the report (make demo).
"""
from pathlib import Path

import nbformat as nbf

md, code = nbf.v4.new_markdown_cell, nbf.v4.new_code_cell

cells = [
    md("# Derivations: from Eqs. (1)–(3) to the critical stiffness\n\n"
       "Everything below is derived by sympy from the model written once in `granfric/model/equations.py`; "
       "the paper's printed equations (transcribed in `granfric/model/paper.py`) are only compared against."),
    code("import numpy as np, sympy as sp\nimport matplotlib\nmatplotlib.use('Agg')\nimport matplotlib.pyplot as plt\n"
         "import granfric as g\nfrom granfric.model import equations as M, paper as P\nfrom granfric.model.derivation import derive\n"
         "sp.init_printing()"),
    md("## 1. The dimensional model, Eqs. (1)–(3) and (7)"),
    code("M.dimensional_equations(stress_coupled=True)"),
    md("The autonomous field in the state $(s, v, z)$, $s = Vt - x$, derived from those equations:"),
    code("M.field(inertia=True, stress_coupled=False)"),
    md("## 2. Dimensionless form, Eqs. (4)–(6)\nDerived by the substitutions of Sec. II and compared with the printed equations:"),
    code("derived = M.dimensionless_field(False)\n"
         "[sp.simplify(a - b) for a, b in zip(derived, P.EQ4_6)], derived"),
    md("## 3. Fixed point (Eq. 8), Jacobian and characteristic polynomial"),
    code("d = derive(True, False)\n{k: d[k] for k in ('fp_l', 'fp_v', 'fp_z')}"),
    code("d['jacobian']"),
    code("d['charpoly']"),
    md("## 4. Hopf condition and the critical stiffness (Eqs. 9 and 10)\n"
       "For the cubic $\\lambda^3 + a_2\\lambda^2 + a_1\\lambda + a_0$ the Routh–Hurwitz condition "
       "$a_2 a_1 = a_0$ is linear in $k$:"),
    code("k_star = d['k_star']\nsp.factor(k_star), sp.simplify(k_star - P.EQ9)"),
    code("qs = derive(False, False)\nqs['k_star'], sp.simplify(qs['k_star'] - P.EQ10), "
         "sp.simplify(sp.limit(k_star, M.SYMBOLS['m'], 0) - qs['k_star'])"),
    md("The Hopf frequency at $k^*$ is the same with and without inertia:"),
    code("sp.factor(d['omega_sq']), sp.simplify(d['omega_sq'] - qs['omega_sq'])"),
    md("Numerically, at $k = k^*$ the Jacobian has a purely imaginary pair:"),
    code("p = g.preset('dry')\nks = float(g.k_star(p))\nks, g.eigenvalues(p.replace(k=ks))"),
    md("## 5. Phase diagrams: $k^*(V)$ for the dry and wet sets"),
    code("V = np.logspace(-8, 0, 2000)\nfig, axes = plt.subplots(1, 2, figsize=(10, 4))\n"
         "for ax, name in zip(axes, ('dry_fit', 'wet')):\n"
         "    q = g.preset(name)\n"
         "    ax.loglog(V, g.k_star(q, V=V), label='k* with inertia (Eq. 9)')\n"
         "    ax.loglog(V, g.k_star_quasistatic(q, V=V), '--', label='k* quasi-static (Eq. 10)')\n"
         "    ax.set(xlabel='V (m/s)', ylabel='k (N/m)', title=f'{name}: stick-slip below the curve')\n"
         "    ax.legend()\nfig.tight_layout()"),
    md("## 6. Steady friction (Eq. 11) and the erratum in Eq. (12)"),
    code("Vs = M.SYMBOLS['V']\nderived = d['dFc_dV']\n"
         "sp.simplify(derived - sp.diff(P.EQ11, Vs)), sp.simplify(derived / P.EQ12_PRINTED)"),
    md("The ratio is $z_m/(R + \\eta V)$, not 1. Central finite differences of the printed Eq. (11) "
       "decide: they follow the derivation."),
    code("h = 1e-10\nfd = (g.steady_friction(p, V=p.V + h) - g.steady_friction(p, V=p.V - h)) / (2 * h)\n"
         "printed = float(P.EQ12_PRINTED.subs(dict(zip(M.PARAM_SYMBOLS, p.as_dict().values()))))\n"
         "float(fd), float(g.steady_friction_slope(p)), printed"),
]

nb = nbf.v4.new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                               "language": "python"}})
out = Path(__file__).with_name("derivations.ipynb")
nbf.write(nb, out)
print(out)
