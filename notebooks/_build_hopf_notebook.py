#!/usr/bin/env python3
"""Build notebooks/hopf_normal_form.ipynb (run: python notebooks/_build_hopf_notebook.py).

The notebook is generated so that its source is reviewable here; it is executed
by the tests (tests/report/test_notebooks.py) and by the report.  It is committed
without outputs.  Budget: well under a minute of execution on a loaded machine.
"""
from pathlib import Path

import nbformat as nbf

md, code = nbf.v4.new_markdown_cell, nbf.v4.new_code_cell

cells = [
    md("# Hopf normal form: is the onset of stick-slip sub- or supercritical?\n\n"
       "The paper (Sec. IV) could not decide the nature of the Hopf bifurcation analytically: in the "
       "quasi-static case the first Lyapunov coefficient \"reduces to zero\", and with inertia \"the "
       "calculation is particularly complex\". This notebook walks through how granfric settles it:\n\n"
       "1. the generic engine (`granfric.analysis.normal_form`) on a system with a known answer, and its normalisation;\n"
       "2. $l_1$ of the granular model along the inertial Hopf curve $k^*(V)$ (Eq. 9), dry and wet, "
       "with the Bautin points (`granfric.analysis.hopf`);\n"
       "3. the quasi-static model: an exact first integral, so the critical system is a nonlinear centre;\n"
       "4. validation against direct integration: the small stable cycle where $l_1 < 0$, and "
       "bistability / hysteresis where $l_1 > 0$ (dry, $k = 800$ N/m, the `fig:f7` caption)."),
    code("import time\n_t_start = time.perf_counter()\n"
         "import warnings\nimport numpy as np, sympy as sp\n"
         "import matplotlib.pyplot as plt\nfrom scipy.integrate import solve_ivp\nfrom scipy.optimize import brentq, fsolve\n"
         "import granfric as g\n"
         "from granfric.analysis.normal_form import first_lyapunov_coefficient, second_lyapunov_coefficient, lyapunov_core\n"
         "from granfric.analysis.hopf import hopf_curve, bautin_points\n"
         "from granfric.analysis.compiled import hopf_summary, _inertial, _param_arrays, _k_star, quasistatic_k_star\n"
         "from granfric.analysis.paper import quasistatic_first_integral, quasistatic_l1\n"
         "from granfric.model.equations import SYMBOLS, field, state_symbols, numeric_rhs\n"
         "from granfric.simulation.integrate import fixed_point_state\n"
         "from granfric.model.params import preset"),

    # ------------------------------------------------------------------ 1. engine
    md("## 1. The engine on the Hopf normal form\n\n"
       "In complex form $\\dot z = i\\omega z + (a + ib) z|z|^2 + (e + if) z|z|^4$, $z = x + iy$; in polar "
       "coordinates $\\dot r = a r^3 + e r^5$. The engine derives the multilinear forms $B, C$ (and $D, E$ "
       "for $l_2$) symbolically and applies Kuznetsov's projection formula. We choose the coefficients "
       "and check that they come back."),
    code("x, y = sp.symbols('x y', real=True)\nR2 = x**2 + y**2\n"
         "omega, a, b, e, f = 2.0, -0.3, 0.7, 0.05, -0.2\n"
         "nf_field = [-omega * y + (a * x - b * y) * R2 + (e * x - f * y) * R2**2,\n"
         "             omega * x + (b * x + a * y) * R2 + (f * x + e * y) * R2**2]\n"
         "nf = first_lyapunov_coefficient(nf_field, (x, y), {x: 0.0, y: 0.0})\n"
         "nf.l1, nf.omega, nf.criticality"),
    md("**Normalisation.** The eigenvector $q$ has unit Euclidean norm and $l_1 = \\mathrm{Re}(c_1)/\\omega$. "
       "For this planar form the unit-norm $q$ is $\\sqrt2$ times the $q$ of $z = x + iy$ and $c_1$ scales "
       "as $|q|^2$, so the expected value is $l_1 = 2a/\\omega$ (and $l_2 = 4e/\\omega$ where $l_1 = 0$). "
       "MatCont's `nf_H` uses the same vectors but reports $\\mathrm{Re}(c_1) = \\omega\\, l_1$ (not divided "
       "by $\\omega$); AUTO reports no coefficient. Only the **sign** is portable between tools."),
    code("expected_l1 = 2 * a / omega\n"
         "print(f'l1 = {nf.l1:.15g}, expected 2a/omega = {expected_l1:.15g}')\n"
         "print(f'MatCont first Lyapunov coefficient = Re(c1) = {nf.c1.real:.15g} = omega * l1 = {omega * nf.l1:.15g}')\n"
         "assert abs(nf.l1 - expected_l1) <= 1e-12 * abs(expected_l1)\n"
         "assert abs(nf.c1.real - omega * nf.l1) <= 1e-12 * abs(nf.c1.real)"),
    md("At a Bautin point ($a = 0$) the second coefficient takes over. Its $l_1$ is exactly 0, so the ball "
       "enclosure of $l_1$ contains 0 and the label is `undecided` (a sign cannot be certified), while $l_2$ "
       "decides the side:"),
    code("bautin_field = [-omega * y - b * y * R2 + (e * x - f * y) * R2**2,  # a = 0\n"
         "                 omega * x + b * x * R2 + (f * x + e * y) * R2**2]\n"
         "nf2 = second_lyapunov_coefficient(bautin_field, (x, y), {x: 0.0, y: 0.0})\n"
         "print(f'l1 = {nf2.l1:.3g} ({nf2.criticality}), l2 = {nf2.l2:.15g}, expected 4e/omega = {4 * e / omega:.15g}')\n"
         "assert nf2.criticality == 'undecided' and nf2.l1_enclosure[0] <= 0 <= nf2.l1_enclosure[1] and abs(nf2.l2 - 4 * e / omega) <= 1e-12 * abs(4 * e / omega)"),

    # ------------------------------------------------------------------ 2. granular model
    md("## 2. The granular model along the inertial Hopf curve\n\n"
       "For each $V$ the stiffness is set to $k^*(V)$ of Eq. (9); the fixed point (Eq. 8) then has a "
       "purely imaginary pair $\\pm i\\omega$ and $l_1$ is evaluated there (state $(s, v, z)$ in SI units, "
       "vectorised over the curve). Bautin points ($l_1 = 0$) are bracketed on the scan and bisected on the "
       "signs of ball enclosures of $l_1$ down to neighbouring doubles, with $l_2$ enclosed there."),
    code("V = np.geomspace(1e-8, 1, 1500)\ncurves, bautins = {}, {}\n"
         "for name in ('dry', 'wet'):\n"
         "    p = preset(name)\n"
         "    curves[name] = hopf_curve(p, V)\n"
         "    bautins[name] = bautin_points(p, 1e-8, 1.0, n=1500)\n"
         "    print(f'{name}: criticality map')\n"
         "    for v0, v1, lab in curves[name].segments():\n"
         "        print(f'    V in [{v0:.3e}, {v1:.3e}] m/s: {lab}')\n"
         "    for bp in bautins[name]:\n"
         "        print(f'    Bautin point: V = {bp.V:.10e} m/s, k* = {bp.k_star:.6g} N/m, '\n"
         "              f'omega = {bp.omega:.6g} rad/s, l2 = {bp.l2:.4g}')"),
    code("colours = {'subcritical': 'tab:red', 'supercritical': 'tab:blue', 'undecided': 'tab:orange', 'degenerate': 'k'}\n"
         "fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))\n"
         "for ax, name in zip(axes, ('dry', 'wet')):\n"
         "    c = curves[name]\n"
         "    for lab, col in colours.items():\n"
         "        ks = np.where(c.criticality == lab, c.k_star, np.nan)\n"
         "        if np.isfinite(ks).any():\n"
         "            ax.loglog(c.V, ks, color=col, lw=2.5, label=f'{lab} (l1 {\">\" if lab == \"subcritical\" else \"<\"} 0)'\n"
         "                      if lab in ('subcritical', 'supercritical') else lab)\n"
         "    ax.loglog([bp.V for bp in bautins[name]], [bp.k_star for bp in bautins[name]], 'k*', ms=12,\n"
         "              label='Bautin point (l1 = 0)')\n"
         "    p = preset(name)\n"
         "    ax.plot(p.V, float(_k_star(p, np.array([p.V]))[0]), 'o', mfc='none', mec='k', ms=9,\n"
         "            label=f'preset V = {p.V:g} m/s')\n"
         "    ax.set(xlabel='V (m/s)', ylabel='k* (N/m)', title=f'{name}: Hopf curve k*(V), Eq. 9')\n"
         "    ax.legend(fontsize=8)\n"
         "fig.tight_layout()"),
    md("So the dry set is subcritical (hysteretic onset) for $V \\lesssim 3$ mm/s, which includes the "
       "paper's dry runs; the wet set is supercritical at its preset $V = 0.2\\,\\mu$m/s, subcritical "
       "between its two Bautin points and supercritical again at high $V$. The presets themselves:"),
    code("hopf_summary(preset('dry')), hopf_summary(preset('wet'))"),

    # ------------------------------------------------------------------ 3. quasi-static
    md("## 3. Quasi-static model: a nonlinear centre\n\n"
       "With $m = 0$ the model is planar in $(s, z)$; with $u = z_m - z$ it is a Liénard equation "
       "(see `granfric.analysis.hopf`). At $k = k^*_{qs}$ (Eq. 10) it has the exact first integral "
       "$G = (1 + c\\dot u)\\exp(-c\\dot u - c^2 H(u))$. Symbolically, $\\frac{d}{dt}\\log G$ along the "
       "field vanishes identically at $k^*_{qs}$, and not at another $k$:"),
    code("S = SYMBOLS\nG = quasistatic_first_integral()\nqs_field = field(False)\ns_, z_ = state_symbols(False)\n"
         "kq_sym = (S['beta'] / S['R'] - S['nu'] / S['eta']) * S['z_m'] / (S['R'] + S['eta'] * S['V'])  # Eq. 10\n"
         "logG = sp.expand_log(sp.log(G), force=True)\n"
         "dlogG = sum(sp.diff(logG, xx) * fx for xx, fx in zip((s_, z_), qs_field))\n"
         "at_kq = sp.cancel(sp.together(dlogG.subs(S['k'], kq_sym)))\n"
         "at_2kq = sp.cancel(sp.together(dlogG.subs(S['k'], 2 * kq_sym)))\n"
         "print(f'd(log G)/dt at k = k*_qs: {at_kq};  at k = 2 k*_qs it is zero: {at_2kq == 0}')"),
    md("Consequently every Lyapunov coefficient vanishes (the paper's \"reduces to zero\" is exact to all "
       "orders); numerically the engine gives $l_1$ and $l_2$ at round-off level:"),
    code("pq = preset('dry', m=0.0)\nnfq = quasistatic_l1(pq, second=True)\n"
         "print(f'k*_qs = {quasistatic_k_star(pq):.6g} N/m, omega = {nfq.omega:.6g} rad/s')\n"
         "print(f'l1 = {nfq.l1:.3e} (round-off scale {nfq.l1_err:.3e}), l2 = {nfq.l2:.3e} (round-off scale {nfq.l2_err:.3e})')"),
    md("A short integration at $k^*_{qs}$ (scipy DOP853, tight tolerances): orbits of several amplitudes "
       "are closed and $G$ is conserved along them; at $1.02\\,k^*_{qs}$ the orbit spirals in and $G$ drifts."),
    code("G_fn = sp.lambdify((s_, z_) + tuple(S[n] for n in pq.as_dict()), G, 'numpy')\n"
         "fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))\n"
         "for fac, ls in ((1.0, '-'), (1.02, ':')):\n"
         "    pk = pq.replace(k=fac * quasistatic_k_star(pq))\n"
         "    sc, _, zc = fixed_point_state(pk)\n"
         "    f_qs = numeric_rhs(pk, inertia=False)\n"
         "    period = 2 * np.pi / nfq.omega\n"
         "    for eps in ((0.01, 0.05, 0.15) if fac == 1.0 else (0.15,)):\n"
         "        sol = solve_ivp(lambda t, yy: f_qs(yy), (0, 3 * period), [sc * (1 + eps), zc], method='DOP853',\n"
         "                        rtol=1e-11, atol=[1e-14 * sc, 1e-14 * pk.z_m], dense_output=True)\n"
         "        tt = np.linspace(0, 3 * period, 1500)\n"
         "        ss, zz = sol.sol(tt)\n"
         "        Gv = G_fn(ss, zz, *pk.as_dict().values())\n"
         "        drift = np.max(np.abs(Gv / Gv[0] - 1))\n"
         "        print(f'k = {fac:g} k*_qs, s0 = (1 + {eps:g}) s_c: max |G/G(0) - 1| over 3 periods = {drift:.2e}')\n"
         "        ax1.plot(ss * 1e6, zz * 1e6, ls, label=f'k = {fac:g} k*_qs, eps = {eps:g}')\n"
         "        ax2.semilogy(tt / period, np.abs(Gv / Gv[0] - 1) + 1e-17, ls, label=f'k = {fac:g} k*_qs, eps = {eps:g}')\n"
         "ax1.set(xlabel='s (um)', ylabel='z (um)', title='quasi-static orbits (dry, m = 0)')\n"
         "ax2.set(xlabel='t / period', ylabel='|G/G(0) - 1|', title='first integral along the orbits')\n"
         "ax1.legend(fontsize=8); ax2.legend(fontsize=8); fig.tight_layout()"),

    # ------------------------------------------------------------------ 4a. l1 < 0
    md("## 4. Validation against direct integration\n\n"
       "### 4a. Where $l_1 < 0$: the small stable cycle\n\n"
       "Dry set at $V = 10$ mm/s (supercritical part of the curve). Just on the unstable side, "
       "$k = k^*(1 - d)$, the critical pair has real part $\\alpha > 0$ and the normal form predicts a "
       "stable cycle with $|w|^2 = -\\alpha/(\\omega l_1)$, i.e. state component $j$ oscillating with "
       "amplitude $2|q_j|\\sqrt{-\\alpha/(\\omega l_1)}$ ($\\propto\\sqrt{|k - k^*|}$). The cycle is found "
       "by shooting on the section $v = V$ (scipy DOP853, rtol $10^{-12}$) from the predicted orbit."),
    code("sym = _inertial(False)\np = preset('dry')\nVa = 0.01\n"
         "c = hopf_curve(p, [Va])\nks, om, l1 = float(c.k_star[0]), float(c.omega[0]), float(c.l1[0])\n"
         "def fp_forms(pk):\n"
         "    pa = _param_arrays(pk)\n"
         "    fp = np.array([float(xx) for xx in sym['fp_fn'](*pa)])\n"
         "    return fp, sym['forms'].evaluate_args(*fp, *pa)\n"
         "_, T0 = fp_forms(p.replace(V=Va, k=ks))\n"
         "q = lyapunov_core(T0[1][None], [T0[2][None], T0[3][None]])['q'][0]\n"
         "print(f'V = {Va} m/s: k* = {ks:.6g} N/m, omega = {om:.6g} rad/s, l1 = {l1:.6g}, |q| = {np.abs(q)}')\n\n"
         "def small_cycle(d):\n"
         "    pk = p.replace(V=Va, k=ks * (1 - d))\n"
         "    fp, T = fp_forms(pk)\n"
         "    lam = np.linalg.eigvals(T[1]); alpha = lam[np.argmax(lam.imag)].real\n"
         "    r = np.sqrt(-alpha / (om * l1)); pred = 2 * np.abs(q) * r\n"
         "    x0 = 2 * r * np.real(q * np.exp(1j * np.angle(-1j / q[1])))  # on v = V, v increasing\n"
         "    f3, P, sc = numeric_rhs(pk), 2 * np.pi / om, pred[[0, 2]]\n"
         "    ev = lambda t, yy: yy[1] - Va\n"
         "    ev.direction = 1\n"
         "    def flow(xi, dense=False):\n"
         "        y0 = [fp[0] + sc[0] * xi[0], Va, fp[2] + sc[1] * xi[1]]\n"
         "        sol = solve_ivp(lambda t, yy: f3(yy), (0, 2.5 * P), y0, method='DOP853', rtol=1e-12,\n"
         "                        atol=1e-13 * np.array([sc[0], Va, sc[1]]), events=ev, dense_output=dense)\n"
         "        i = np.argmax(sol.t_events[0] > 0.3 * P)\n"
         "        return sol.t_events[0][i], sol.y_events[0][i], sol\n"
         "    def miss(xi):\n"
         "        ye = flow(xi)[1]\n"
         "        return np.array([(ye[0] - fp[0]) / sc[0], (ye[2] - fp[2]) / sc[1]]) - xi\n"
         "    with warnings.catch_warnings():\n"
         "        warnings.simplefilter('ignore', RuntimeWarning)\n"
         "        xi = fsolve(lambda z: miss(z) / np.linalg.norm(z), [x0[0] / sc[0], x0[2] / sc[1]], xtol=1e-12)\n"
         "    Tm, _, sol = flow(xi, dense=True)\n"
         "    Y = sol.sol(np.linspace(0, Tm, 2001))\n"
         "    return (Y.max(1) - Y.min(1)) / 2, pred, np.abs(miss(xi)).max()\n\n"
         "ds = np.array([1e-3, 3e-3, 1e-2])\nmeasured, predicted = [], []\n"
         "for d in ds:\n"
         "    amp, pred, res = small_cycle(d)\n"
         "    measured.append(amp); predicted.append(pred)\n"
         "    print(f'd = {d:g}: amplitude (s, v, z) measured {amp}, predicted {pred}, '\n"
         "          f'rel. diff {np.abs(amp / pred - 1).max():.2%}, shooting residual {res:.1e}')\n"
         "measured, predicted = np.array(measured), np.array(predicted)\n"
         "slope = np.polyfit(np.log(ds), np.log(measured[:, 1]), 1)[0]\n"
         "print(f'slope of log(v amplitude) vs log d: {slope:.4f} (sqrt law: 0.5)')\n"
         "assert np.all(np.abs(measured / predicted - 1) < 0.05) and abs(slope - 0.5) < 0.02"),
    code("fig, ax = plt.subplots(figsize=(5.5, 4))\nsq = np.sqrt(ds * ks)\n"
         "ax.plot(sq, measured[:, 1] * 1e3, 'o', ms=8, label='direct integration (shooting)')\n"
         "ax.plot(sq, predicted[:, 1] * 1e3, 'k--', label='normal form: 2|q_v| sqrt(-alpha/(omega l1))')\n"
         "ax.set(xlabel='sqrt(|k - k*|)  (sqrt(N/m))', ylabel='v amplitude (mm/s)',\n"
         "       title=f'dry, V = {Va} m/s: supercritical (l1 < 0)')\nax.legend(fontsize=8); fig.tight_layout()"),

    # ------------------------------------------------------------------ 4b. l1 > 0
    md("### 4b. Where $l_1 > 0$: bistability and hysteresis at $k = 800$ N/m\n\n"
       "The `fig:f7` caption's parameters are the dry preset with $k = 800$ N/m. The Hopf velocity $V_H$ "
       "solves $k^*(V_H) = 800$ N/m; there $l_1 > 0$. For $V > V_H$ the fixed point is linearly stable. "
       "We integrate the full hybrid model (real stick phase) with `granfric.simulate(method='rk4')`."),
    code("p8 = preset('dry', k=800.0)\n"
         "VH = brentq(lambda v_: _k_star(p8, np.array([v_]))[0] - 800.0, 1e-7, 1e-2, rtol=1e-13)\n"
         "hs = hopf_summary(p8.replace(V=VH))\n"
         "print(f\"V_H = {VH:.7e} m/s, omega = {hs['omega']:.5g} rad/s, l1 = {hs['l1']:.5g} ({hs['criticality']})\")\n"
         "for fac in (0.999, 1.002):\n"
         "    print(f'  max Re(lambda) at {fac} V_H = {g.eigenvalues(p8.replace(V=fac * VH)).real.max():+.3e} 1/s')\n\n"
         "def sim(V, T, y0):\n"
         "    return g.simulate(p8.replace(V=V), T, y0=y0, method='rk4', n_out=8001)\n"
         "def sticks_late(r, window=10.0):\n"
         "    return any(t > r.t[-1] - window and kind == 'stick' for t, kind in r.transitions)\n\n"
         "# developed stick-slip: from the fig:f7 perturbation z0 = z_c - 0.4 um at 0.9 V_H, followed up to 0.999 V_H\n"
         "yss = fixed_point_state(p8.replace(V=0.9 * VH), dz=-0.4e-6)\n"
         "for fac in (0.9, 0.95, 0.98, 0.99, 0.995, 0.999):\n"
         "    r = sim(fac * VH, 40.0, yss)\n"
         "    yss = np.array([r.s[-1], r.v[-1], r.z[-1]])\n"
         "assert sticks_late(r)"),
    md("At $V = 1.002\\,V_H$ (stable side, inside the window): a small perturbation of the fixed point "
       "($z_0 = z_c - 0.002\\,\\mu$m) decays, while the developed stick-slip state continued from "
       "$0.999\\,V_H$ keeps sticking."),
    code("Vin = 1.002 * VH\nr_small = sim(Vin, 60.0, fixed_point_state(p8.replace(V=Vin), dz=-0.002e-6))\n"
         "r_big = sim(Vin, 60.0, yss)\n"
         "early, late = (r_small.t > 5) & (r_small.t < 15), r_small.t > 50\n"
         "print(f'small perturbation: v peak-to-peak {np.ptp(r_small.v[early]):.3e} m/s (5-15 s) -> '\n"
         "      f'{np.ptp(r_small.v[late]):.3e} m/s (50-60 s), sticks late: {sticks_late(r_small)}')\n"
         "print(f'developed stick-slip: sticks late: {sticks_late(r_big)}, '\n"
         "      f'{sum(k_ == \"stick\" for t_, k_ in r_big.transitions)} stick events in 60 s')\n"
         "alpha_in = g.eigenvalues(p8.replace(V=Vin)).real.max()\n"
         "print(f'  decay 10 s -> 55 s: measured x{np.ptp(r_small.v[late]) / np.ptp(r_small.v[early]):.3f}, '\n"
         "      f'linear rate exp({alpha_in:.4f} * 45 s) = x{np.exp(alpha_in * 45):.3f}')\n"
         "assert sticks_late(r_big) and not sticks_late(r_small) and np.ptp(r_small.v[late]) < np.ptp(r_small.v[early])\n"
         "fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8))\n"
         "ax1.plot(r_small.t, (r_small.v - Vin) * 1e6, lw=0.8)\n"
         "ax1.set(xlabel='t (s)', ylabel='v - V (um/s)', title='V = 1.002 V_H, small perturbation: decays')\n"
         "m_ = r_big.t > 55\n"
         "ax2.plot(r_big.t[m_], r_big.v[m_] * 1e6, lw=0.8)\n"
         "ax2.set(xlabel='t (s)', ylabel='v (um/s)', title='V = 1.002 V_H, developed stick-slip: persists')\n"
         "fig.tight_layout()"),
    md("Following the stick-slip branch with slowly increasing $V$ (each run continued from the end state of "
       "the previous one) gives the hysteresis loop; a coarse bisection with 40 s runs locates the upper edge. "
       "`benchmarks/hysteresis_window.py` does this with 80 s and 240 s runs to $10^{-10}$ relative and "
       "extrapolates in the run length."),
    code("facs = np.array([0.996, 0.998, 1.0, 1.001, 1.002, 1.003, 1.0035, 1.004, 1.0045, 1.005, 1.006])\n"
         "amp_up, kept, y = [], [], yss\n"
         "for fac in facs:\n"
         "    r = sim(fac * VH, 40.0, y)\n"
         "    late = r.t > 30\n"
         "    amp_up.append(0.5 * np.ptp(r.v[late])); kept.append(sticks_late(r))\n"
         "    if sticks_late(r):\n"
         "        y = y_last = np.array([r.s[-1], r.v[-1], r.z[-1]])\n"
         "        f_last = fac\n"
         "lo, hi = f_last, facs[facs > f_last][0]\n"
         "for _ in range(8):\n"
         "    mid = 0.5 * (lo + hi)\n"
         "    lo, hi = (mid, hi) if sticks_late(sim(mid * VH, 40.0, y_last)) else (lo, mid)\n"
         "V_up = 0.5 * (lo + hi) * VH\n"
         "print(f'upper edge (40 s runs, coarse): V_upper = {V_up / VH:.5f} V_H; window width {V_up - VH:.3e} m/s '\n"
         "      f'= {(V_up - VH) / VH:.3e} V_H')\n"
         "fig, ax = plt.subplots(figsize=(6, 4))\n"
         "amp_up, kept = np.array(amp_up), np.array(kept)\n"
         "ax.plot(facs[kept], amp_up[kept] * 1e6, 'o-', label='stick-slip followed with increasing V')\n"
         "ax.plot(facs[~kept], amp_up[~kept] * 1e6, 'x', ms=8, color='tab:gray',\n"
         "        label='no stick in 30-40 s: decaying transient (lost)')\n"
         "ax.plot([1, facs[-1]], [0, 0], 'k-', lw=3, label='stable fixed point (V > V_H)')\n"
         "ax.plot([facs[0], 1], [0, 0], 'k:', lw=2, label='unstable fixed point (V < V_H)')\n"
         "ax.axvline(1, color='tab:red', lw=0.8, label='V_H (Hopf, l1 > 0)')\n"
         "ax.axvline(V_up / VH, color='tab:green', lw=0.8, label='V_upper (coarse, 40 s runs)')\n"
         "ax.set(xlabel='V / V_H', ylabel='half range of v, last 10 s (um/s)',\n"
         "       title='dry, k = 800 N/m: hysteresis window [V_H, V_upper]')\n"
         "ax.legend(fontsize=8); fig.tight_layout()"),
    code("print(f'notebook executed in {time.perf_counter() - _t_start:.1f} s')"),
]

nb = nbf.v4.new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                               "language": "python"}})
out = Path(__file__).with_name("hopf_normal_form.ipynb")
nbf.write(nb, out)
print(out)
