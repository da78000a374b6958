"""Tests of the work-precision diagrams."""
import numpy as np
import pytest

from granfric import ParameterError, fixed_point_state, preset
from granfric.report.work_precision import plot_work_precision, work_precision

DRY = preset("dry")                 # fig:f2 caption
F5 = DRY.replace(V=50e-3)           # fig:f5 caption: smooth inertial oscillation


def _slope(rows):
    dt = np.array([r["tol_or_dt"] for r in rows])
    err = np.array([r["error"] for r in rows])
    return np.polyfit(np.log(dt), np.log(err), 1)[0], err


def test_rk4_state_error_falls_at_order_4():
    # dt from 0.5x to 2x the default step 0.5/lambda_fast (the asymptotic range: at 4x,
    # lambda_fast dt = 2, the fast mode is not yet resolved to order 4)
    rows = work_precision(F5, 0.2, y0=fixed_point_state(F5, -1e-7), methods=("rk4",),
                          dts=(6.5e-5, 3.25e-5, 1.625e-5), measure="state")
    assert [r["method"] for r in rows] == ["rk4"] * 3
    assert all(r["measure"] == "state" for r in rows)
    slope, err = _slope(rows)
    assert np.all(err > 1e-12), err                    # above the reference's own accuracy
    assert 3.7 < slope < 4.3, (slope, err)
    nfev = [r["n_rhs_evals"] for r in rows]
    assert all(b > a for a, b in zip(nfev, nfev[1:]))
    # no events: 4 evaluations per step, and the sub-steps that locate the extrema of v, s and z (90 here)
    assert 4 * 0.2 / 1.625e-5 <= nfev[-1] <= 1.005 * 4 * 0.2 / 1.625e-5


def test_rk4_stick_slip_period_error_falls_at_order_4():
    # located events keep the order of the scheme for the period (fig:f2)
    rows = work_precision(DRY, 12.0, methods=("rk4",), dts=(2.2e-4, 1.1e-4, 5.5e-5))
    assert rows[0]["measure"] == "period"
    assert rows[0]["reference"] == pytest.approx(1.9068806762750, rel=1e-9)   # DOP853 rtol 1e-13
    slope, err = _slope(rows)
    assert 3.6 < slope < 4.4, (slope, err)


def test_adaptive_rows_and_plot(tmp_path):
    rows = work_precision(F5, 0.05, y0=fixed_point_state(F5, -1e-7), methods=("dop853", "radau"),
                          tolerances=(1e-5, 1e-9), measure="state", case="f5")
    assert [(r["method"], r["tol_or_dt"]) for r in rows] == [("dop853", 1e-5), ("dop853", 1e-9),
                                                             ("radau", 1e-5), ("radau", 1e-9)]
    for r in rows:
        assert set(r) >= {"method", "tol_or_dt", "error", "n_rhs_evals", "wall_time"}
        assert r["n_rhs_evals"] > 0 and r["wall_time"] > 0 and r["case"] == "f5"
    for m in ("dop853", "radau"):
        loose, tight = (r["error"] for r in rows if r["method"] == m)
        assert tight < loose, m
    path = plot_work_precision(rows, tmp_path / "wp.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wp.png"]   # no temporary file left


def test_bad_arguments():
    with pytest.raises(ParameterError, match="valid methods"):
        work_precision(F5, 0.01, methods=("euler",))
    with pytest.raises(ParameterError, match="measure"):
        work_precision(F5, 0.01, measure="energy")
    with pytest.raises(ParameterError, match="rtol"):
        work_precision(F5, 0.01, methods=("dop853",), tolerances=(0.0,))
    with pytest.raises(ParameterError, match="two slips"):
        work_precision(F5, 0.01, y0=fixed_point_state(F5, -1e-7), methods=("rk4",), dts=(1e-4,),
                       measure="period")
