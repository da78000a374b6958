"""Coefficient tables of the compiled adaptive methods (published facts, transcribed with their sources).

Dormand-Prince 8(5,3)
---------------------
The explicit Runge-Kutta pair of order 8 with embedded estimators of orders 5 and 3
(Dormand & Prince 1981, "High order embedded Runge-Kutta formulae", J. Comput. Appl. Math. 7, 67-75;
in the form of Hairer, Norsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
Springer 1993, Sec. II.10, code ``dop853.f``).  Twelve stages; the thirteenth evaluation,
at the new state, is the first stage of the next step (FSAL).  The error estimate is
Hairer's: ``err = |err5|^2 / sqrt(|err5|^2 + 0.01 |err3|^2)`` with ``err5 = h sum E5 K`` and
``err3 = h sum E3 K``, of order 7 (step-size exponent 1/8).

Rodas4 (RODAS)
--------------
The stiffly accurate, L-stable Rosenbrock method of order 4 with an embedded solution of
order 3, six stages (Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
Springer 1996, Sec. VI.4, code ``rodas.f``, subroutine ``ROCOE`` with ``METH = 1``).  The
numbers are Hairer's 16-digit decimals, transcribed from ``rodas.f`` as reproduced in
SciML OrdinaryDiffEq.jl (``Rodas4Tableau``, file ``rosenbrock_tableaus.jl``) and in
*Numerical Recipes* 3rd ed. (``StepperRoss``), which agree digit for digit.  The table is
in the formulation of ``rodas.f`` (Hairer & Wanner Sec. IV.7, Eq. 7.4'), which avoids
products with the Jacobian: for an autonomous ``y' = f(y)`` with ``J = f'(y0)``, the
stages ``u_i`` solve

    (I / (h gamma) - J) u_i = f(y0 + sum_{j<i} a_ij u_j) + (1/h) sum_{j<i} c_ij u_j,

and ``y1 = y0 + sum m_i u_i``, the embedded ``yhat1 = y0 + sum mhat_i u_i``.  The method is
stiffly accurate: ``m_i = a_6i`` for i < 6 (``y1`` is the last stage's argument plus
``u_6``), ``mhat_i = a_6i`` (the last stage's argument), so the error estimate
``y1 - yhat1 = u_6``.  The nodes ``alpha_i`` and the sums ``gamma_i`` of the original
formulation (``C2..C4``, ``D1..D4`` of ``rodas.f``) are kept for checks of the transcription
(they enter only non-autonomous problems): ``Gamma^-1 = diag(1/gamma) - C``,
``alpha = A Gamma`` has row sums ``alpha_i`` and ``Gamma`` has row sums ``gamma_i``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["DOP853_A", "DOP853_B", "DOP853_C", "DOP853_E3", "DOP853_E5", "DOP853_ERROR_ORDER", "DOP853_STAGES",
           "ROS4_A", "ROS4_C", "ROS4_E", "ROS4_ERROR_ORDER", "ROS4_GAMMA", "ROS4_GAMMA_SUMS", "ROS4_M", "ROS4_MHAT",
           "ROS4_NODES", "ROS4_ORDER", "ROS4_STAGES"]

#: stages of one step (the field at the new state is the next step's first stage)
DOP853_STAGES = 12
#: order of the error estimate (the step-size controller uses the exponent -1/(order + 1))
DOP853_ERROR_ORDER = 7
#: nodes c_i
DOP853_C = np.array([
    0.0,
    0.05260015195876773,
    0.0789002279381516,
    0.1183503419072274,
    0.2816496580927726,
    0.3333333333333333,
    0.25,
    0.3076923076923077,
    0.6512820512820513,
    0.6,
    0.8571428571428571,
    1.0,
])
#: stage matrix a_ij (lower triangular), row i from the stages j < i
DOP853_A = np.zeros((12, 12))
DOP853_A[1, 0] = 0.05260015195876773
DOP853_A[2, 0] = 0.0197250569845379
DOP853_A[2, 1] = 0.0591751709536137
DOP853_A[3, 0] = 0.02958758547680685
DOP853_A[3, 2] = 0.08876275643042054
DOP853_A[4, 0] = 0.2413651341592667
DOP853_A[4, 2] = -0.8845494793282861
DOP853_A[4, 3] = 0.924834003261792
DOP853_A[5, 0] = 0.037037037037037035
DOP853_A[5, 3] = 0.17082860872947386
DOP853_A[5, 4] = 0.12546768756682242
DOP853_A[6, 0] = 0.037109375
DOP853_A[6, 3] = 0.17025221101954405
DOP853_A[6, 4] = 0.06021653898045596
DOP853_A[6, 5] = -0.017578125
DOP853_A[7, 0] = 0.03709200011850479
DOP853_A[7, 3] = 0.17038392571223998
DOP853_A[7, 4] = 0.10726203044637328
DOP853_A[7, 5] = -0.015319437748624402
DOP853_A[7, 6] = 0.008273789163814023
DOP853_A[8, 0] = 0.6241109587160757
DOP853_A[8, 3] = -3.3608926294469414
DOP853_A[8, 4] = -0.868219346841726
DOP853_A[8, 5] = 27.59209969944671
DOP853_A[8, 6] = 20.154067550477894
DOP853_A[8, 7] = -43.48988418106996
DOP853_A[9, 0] = 0.47766253643826434
DOP853_A[9, 3] = -2.4881146199716677
DOP853_A[9, 4] = -0.590290826836843
DOP853_A[9, 5] = 21.230051448181193
DOP853_A[9, 6] = 15.279233632882423
DOP853_A[9, 7] = -33.28821096898486
DOP853_A[9, 8] = -0.020331201708508627
DOP853_A[10, 0] = -0.9371424300859873
DOP853_A[10, 3] = 5.186372428844064
DOP853_A[10, 4] = 1.0914373489967295
DOP853_A[10, 5] = -8.149787010746927
DOP853_A[10, 6] = -18.52006565999696
DOP853_A[10, 7] = 22.739487099350505
DOP853_A[10, 8] = 2.4936055526796523
DOP853_A[10, 9] = -3.0467644718982196
DOP853_A[11, 0] = 2.273310147516538
DOP853_A[11, 3] = -10.53449546673725
DOP853_A[11, 4] = -2.0008720582248625
DOP853_A[11, 5] = -17.9589318631188
DOP853_A[11, 6] = 27.94888452941996
DOP853_A[11, 7] = -2.8589982771350235
DOP853_A[11, 8] = -8.87285693353063
DOP853_A[11, 9] = 12.360567175794303
DOP853_A[11, 10] = 0.6433927460157636
#: weights b_i of the order-8 solution
DOP853_B = np.array([
    0.054293734116568765,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450312892752409,
    1.8915178993145003,
    -5.801203960010585,
    0.3111643669578199,
    -0.1521609496625161,
    0.20136540080403034,
    0.04471061572777259,
])
#: weights of the order-3 error estimator over the 12 stages and the FSAL stage (b_i - bhat_i)
DOP853_E3 = np.array([
    -0.18980075407240762,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450312892752409,
    1.8915178993145003,
    -5.801203960010585,
    -0.4226823213237919,
    -0.1521609496625161,
    0.20136540080403034,
    0.02265179219836082,
    0.0,
])
#: weights of the order-5 error estimator over the 12 stages and the FSAL stage (b_i - bhat_i)
DOP853_E5 = np.array([
    0.01312004499419488,
    0.0,
    0.0,
    0.0,
    0.0,
    -1.2251564463762044,
    -0.4957589496572502,
    1.6643771824549864,
    -0.35032884874997366,
    0.3341791187130175,
    0.08192320648511571,
    -0.022355307863886294,
    0.0,
])


# --------------------------------------------------------------------------- Rodas4
#: stages of one Rodas4 step (one Jacobian, one LU factorisation, six field evaluations of which
#: the first is the rate at the start)
ROS4_STAGES = 6
#: order of the Rodas4 solution
ROS4_ORDER = 4
#: order of the embedded solution (the step-size controller uses the exponent -1/(order + 1))
ROS4_ERROR_ORDER = 3
#: the diagonal gamma_ii = gamma of every stage (rodas.f: GAMMA)
ROS4_GAMMA = 0.25
#: stage matrix a_ij (strictly lower triangular) of the formulation in u_i (rodas.f: A21 .. A54, A6j = A5j, A65 = 1)
ROS4_A = np.zeros((6, 6))
ROS4_A[1, 0] = 1.544
ROS4_A[2, 0] = 0.9466785280815826
ROS4_A[2, 1] = 0.2557011698983284
ROS4_A[3, 0] = 3.314825187068521
ROS4_A[3, 1] = 2.896124015972201
ROS4_A[3, 2] = 0.9986419139977817
ROS4_A[4, 0] = 1.221224509226641
ROS4_A[4, 1] = 6.019134481288629
ROS4_A[4, 2] = 12.53708332932087
ROS4_A[4, 3] = -0.6878860361058950
ROS4_A[5, :4] = ROS4_A[4, :4]
ROS4_A[5, 4] = 1.0
#: coupling matrix c_ij (strictly lower triangular), divided by h in the stages (rodas.f: C21 .. C65)
ROS4_C = np.zeros((6, 6))
ROS4_C[1, 0] = -5.6688
ROS4_C[2, 0] = -2.430093356833875
ROS4_C[2, 1] = -0.2063599157091915
ROS4_C[3, 0] = -0.1073529058151375
ROS4_C[3, 1] = -9.594562251023355
ROS4_C[3, 2] = -20.47028614809616
ROS4_C[4, 0] = 7.496443313967647
ROS4_C[4, 1] = -10.24680431464352
ROS4_C[4, 2] = -33.99990352819905
ROS4_C[4, 3] = 11.70890893206160
ROS4_C[5, 0] = 8.083246795921522
ROS4_C[5, 1] = -7.981132988064893
ROS4_C[5, 2] = -31.52159432874371
ROS4_C[5, 3] = 16.31930543123136
ROS4_C[5, 4] = -6.058818238834054
#: weights m_i of the order-4 solution (stiffly accurate: the last row of a, then 1)
ROS4_M = np.array([*ROS4_A[5, :5], 1.0])
#: weights mhat_i of the embedded order-3 solution (the argument of the last stage)
ROS4_MHAT = np.array([*ROS4_A[5, :5], 0.0])
#: weights of the error estimate y1 - yhat1 (= u_6)
ROS4_E = ROS4_M - ROS4_MHAT
#: nodes alpha_i of the original formulation (rodas.f: 0, C2, C3, C4, 1, 1), for checks
ROS4_NODES = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
#: row sums gamma_i of (gamma_ij) (rodas.f: D1 .. D4, then 0, 0), for checks
ROS4_GAMMA_SUMS = np.array([0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0])
