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
"""
from __future__ import annotations

import numpy as np

__all__ = ["DOP853_A", "DOP853_B", "DOP853_C", "DOP853_E3", "DOP853_E5", "DOP853_ERROR_ORDER", "DOP853_STAGES"]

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
