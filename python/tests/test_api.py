"""Shapes, units in the docstrings, configurations."""
import inspect as pyinspect

import numpy as np
import pytest

import mskstab


def test_simulation_arrays_have_the_documented_shapes():
    run = mskstab.simulate(overrides=["scenario.t_final=1.0"], sample=0.005)
    n = 201
    assert run.t.shape == (n,) and run.t[0] == 0 and run.t[-1] == pytest.approx(1.0)
    assert run.x.shape == (n, 2) and run.theta.shape == (n, 2) and run.thetadot.shape == (n, 2)
    assert run.alpha.shape == (n, 6)
    assert run.x_d.shape == (2,) and run.v_d.shape == (6,)
    np.testing.assert_allclose(run.x[0], run.config.to_dict()["scenario"]["x0"])
    assert (run.alpha >= 0).all()  # tensions after the clamp [N]
    assert run.controller == "fbff"
    assert isinstance(run.outcome.peak_tension, float)


def test_inspect_arrays():
    m = mskstab.inspect()
    shapes = {"theta_d": (2,), "x_d": (2,), "J": (2, 2), "W": (2, 6), "Jhat": (6, 2), "q_d": (6,), "v_d": (6,),
              "k_e": (6,), "M": (2, 2), "K_ff": (2, 2), "K_ff_eigenvalues": (2,)}
    for k, shape in shapes.items():
        assert m[k].shape == shape, k
    np.testing.assert_allclose(m["x_d"], [-0.2, 0.2])
    assert m["units"]["K_ff"] == "N m/rad"
    fb = mskstab.inspect(overrides=["controller.kind=fb"])
    assert not fb["v_d"].any()


def test_charts_and_maps_shapes():
    c = mskstab.chart(overrides=["analysis.chart_points=3", "analysis.grid_spacing=0.05"], threads=1)
    for kind in (c.fbff, c.fb):
        assert kind["gains"]["spectral_abscissa"].shape == (3, 3)
        assert kind["gains"]["kp"].shape == (3,) and kind["delays"]["T"].shape == (3,)
        assert kind["gains"]["lk_target"].dtype == bool
    pm = mskstab.potential_map(overrides=["analysis.target_grid_spacing=0.1"])
    d = pm.maps["default"]
    assert d["x"].shape == (len(d["unique_minimum"]), 2)


def test_roots_say_what_the_linearisation_describes():
    fb = mskstab.roots(controller="fb")
    assert fb.clamp_active_at_target and fb.linearisation_describes.startswith("unclamped arm")
    assert fb.summary["clamp_active_at_target"] and list(fb.summary["clamped_muscles"]) == [1, 2, 3, 4, 5, 6]
    assert fb.delay_margin == pytest.approx(0.26357, abs=1e-5) and fb.delay_margin_reason is None
    assert fb.unstable_count_at_least == fb.unstable_count == 2
    assert fb.roots_status == ["certified"] * len(fb.roots)
    ct = fb.clamped_target  # the clamped arm: half the gains plus a sector term (issue 24)
    assert ct["mean_gain_verdict"] == "stable" and ct["mean_gain_delay_margin"] == pytest.approx(0.47234, abs=1e-4)
    assert ct["small_gain"] and 0.4 <= ct["small_gain_up_to_delay"] < ct["mean_gain_delay_margin"]
    fbff = mskstab.roots(controller="fbff")
    assert not fbff.clamp_active_at_target and fbff.linearisation_describes == "arm" and fbff.clamped_target is None
    assert fbff.delay_margin is None and fbff.delay_margin_reason.startswith("none: stable for every delay")
    c = mskstab.chart(overrides=["analysis.chart_points=2", "analysis.grid_spacing=0.05"], threads=1)
    assert c.fb["clamp_active_at_target"] and not c.fbff["clamp_active_at_target"]


def test_every_function_and_field_has_a_docstring_with_units():
    doc = mskstab.simulate.__doc__
    for unit in ["[s]", "[m]", "[rad]", "[N]", "(n, muscles)", "controller", "InputError", "KeyboardInterrupt"]:
        assert unit in doc, unit
    for name, obj in vars(mskstab).items():
        if name.startswith("_"):
            continue
        if callable(obj):
            assert obj.__doc__ and len(obj.__doc__) > 20, name
        if pyinspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                assert member.__doc__ and len(member.__doc__.strip()) > 3, f"{name}.{attr}"


def test_config_round_trips():
    c = mskstab.Config({"controller": {"delay": 0.25}, "scenario.t_final": 3})
    assert c.to_dict()["controller"]["delay"] == 0.25
    assert c.to_dict()["scenario"]["t_final"] == 3.0
    assert mskstab.Config.from_toml(c.to_toml()) == c
    assert mskstab.Config.from_dict(c.to_dict()) == c
    assert c.with_overrides(["controller.delay=0.3"]).to_dict()["controller"]["delay"] == 0.3
    assert mskstab.Config() == mskstab.paper_config() != c
    assert "delay" in mskstab.Config().documented_toml()
    # a Config and overrides, a dict with numpy values, and a path all work
    assert mskstab.simulate(c, ["scenario.t_final=0.5"]).t[-1] == pytest.approx(0.5)
    assert mskstab.Config({"scenario": {"x_d": np.array([-0.2, 0.25])}}).to_dict()["scenario"]["x_d"] == [-0.2, 0.25]


def test_design_calls():
    f = mskstab.design_force()
    assert f.k_e.shape == (6,) and f.summary["status"]
    t = mskstab.tune(overrides=["design.nlopt.max_evaluations=12", "design.nlopt.local_evaluations=0"])
    assert t.history_x.shape == (len(t.history_objective), len(t.variables))
    assert set(t.summary["gains"]) == {"kp", "kv", "gamma"}


def test_analyses_of_another_arm():
    """Issue 27: roots, chart and design_force take any arm (here three joints, ten muscles)."""
    arm = ['arm.preset="three-link-10"']
    c = mskstab.chart(overrides=arm + ["analysis.chart_points=3"])
    g = c.fbff["gains"]
    assert g["spectral_abscissa"].shape == (3, 3)
    assert "lk_target" not in g and "lk_workspace" not in g  # (26)-(27) are derived for two joints
    assert c.summary["fbff"]["lk"].startswith("not derived")
    f = mskstab.design_force(overrides=arm)
    assert f.k_e.shape == (10,) and f.summary["status"] == "converged_locally"
    assert min(f.summary["targets"][0]["v_d"]) >= 10 - 1e-6
    r = mskstab.roots(overrides=arm)
    assert r.complete


def test_simulate_inspect_and_maps_of_another_arm(tmp_path):
    """Issue 27: simulate, inspect, potential_map and basin on three joints and ten muscles."""
    arm = ['arm.preset="three-link-10"']
    run = mskstab.simulate(overrides=arm + ["scenario.t_final=1"])
    assert run.arm == "three-link-10"
    n = len(run.t)
    assert run.theta.shape == (n, 3) and run.thetadot.shape == (n, 3) and run.alpha.shape == (n, 10)
    assert run.v_d.shape == (10,) and run.summary["arm"]["joints"] == 3
    run.save(tmp_path / "sim")
    header = (tmp_path / "sim" / "trajectory.csv").read_text().splitlines()[0]
    assert "theta3 [rad]" in header and "alpha10 [N]" in header
    i = mskstab.inspect(overrides=arm)
    assert i["J"].shape == (2, 3) and i["K_ff"].shape == (3, 3) and "K_ff_null_space_eigenvalues" in i
    with pytest.raises(mskstab.InputError, match="theta and x are for the paper's arm"):
        mskstab.inspect(overrides=arm, theta=[0.1, 1.0])
    pm = mskstab.potential_map(overrides=arm + ["analysis.target_grid_spacing=0.2", "analysis.potential.grid=[8,4]"])
    (name, m), = pm.maps.items()
    assert name == "three-link-10" and m["theta"].shape == (len(m["x"]), 3)
    b = mskstab.basin(overrides=arm + ["basin.grid_spacing=0.16", "basin.min_spacing=0.16", "basin.delay_points=0"])
    assert b.summary["arm"] == "three-link-10" and b.summary["lk_derived"] is False


def test_tune_schedule_designs_a_schedule_with_checked_gradients(tmp_path):
    """Issue 29: the schedule design, with Ipopt on exact gradients checked against central
    differences at its start; the result saves as the command's files."""
    r = mskstab.tune_schedule(solver="ipopt", overrides=["design.ipopt.max_iterations=3", "design.peak_max=240"])
    s = r.summary
    assert r.variables == [f"{g}[{k}]" for g in ("gamma", "kp", "kv") for k in (1, 2, 3)]
    assert r.history_x.shape == (len(r.history_objective), 9)
    assert s["gradient_check"]["worst_relative_error"] < 1e-6
    assert list(s["schedule"]["knots"]) == [0.0, 0.4, 0.8]
    assert s["final_gains"]["gamma"] == s["schedule"]["gamma"][-1]
    assert r.constant_outcome.settling_time_1mm > 1.7  # the paper's FB+FF gains: 1.744 s
    r.save(tmp_path / "s")
    assert {"best.json", "history.csv", "schedule.csv", "gradient_check.csv"} <= {p.name for p in (tmp_path / "s").iterdir()}


def test_tune_schedule_designs_the_error_blend(tmp_path):
    """Issue 29's second family: the far and near values of the error blend, the near ones the
    final gains; its schedule.csv runs over the measured error."""
    r = mskstab.tune_schedule(overrides=['design.schedule.driven_by="error"', "design.nlopt.max_evaluations=20",
                                         "design.nlopt.local_evaluations=5"])
    s = r.summary
    assert r.variables == [f"{g}[{k}]" for g in ("gamma", "kp", "kv") for k in ("far", "near")]
    assert r.history_x.shape == (len(r.history_objective), 6)
    assert s["schedule"]["driven_by"] == "error" and "knots" not in s["schedule"]
    assert s["schedule"]["error_scale"] == 0.05
    assert s["final_gains"]["kp"] == s["schedule"]["kp"][1]
    assert "error blend at e0 = 50 mm" in repr(r)
    r.save(tmp_path / "b")
    with open(tmp_path / "b" / "schedule.csv") as f:
        assert f.readline().startswith("error [m],gamma [N]")
