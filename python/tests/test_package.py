"""The Python package's own layer (issue 28): keyword shortcuts, suggestions for unknown names,
signatures, reprs, grid-shaped maps, integer codes, data frames, python -m mskstab."""
import inspect
import os
import pickle
import re
import subprocess
import sys

import numpy as np
import pytest

import mskstab


def test_shortcuts_are_the_overrides_they_stand_for():
    a = mskstab.simulate(delay=0.4, kp=20, t_final=3)
    b = mskstab.simulate(overrides=["controller.delay=0.4", "controller.fbff.kp=20", "scenario.t_final=3"])
    assert np.array_equal(a.x, b.x) and np.array_equal(a.alpha, b.alpha)
    # kp of the controller that runs: FB's gains with controller='fb'
    c = mskstab.simulate(controller="fb", kp=30, kv=5)
    d = mskstab.simulate(overrides=["controller.fb.kp=30", "controller.fb.kv=5"], controller="fb")
    assert np.array_equal(c.x, d.x)
    # a list and a string
    e = mskstab.simulate(x0=[0.1, 0.4], method="dopri5")
    assert e.config.to_dict()["scenario"]["x0"] == [0.1, 0.4]
    assert e.config.to_dict()["solver"]["method"] == "dopri5"


def test_unknown_names_get_the_closest_one():
    with pytest.raises(TypeError, match="did you mean 'delay'"):
        mskstab.simulate(dela=0.4)
    with pytest.raises(mskstab.InputError, match=r"did you mean controller\.fbff\.kp or controller\.fb\.kp or controller\.schedule\.kp\?"):
        mskstab.simulate(overrides=["controller.Kp=3"])
    with pytest.raises(mskstab.InputError, match=r"controller\.delay = -1 s"):
        mskstab.simulate(delay=-1)
    with pytest.raises(mskstab.InputError, match="nan"):
        mskstab.simulate(delay=float("nan"))


def test_signatures_and_reprs():
    sig = inspect.signature(mskstab.simulate)
    assert list(sig.parameters)[:4] == ["config", "overrides", "controller", "sample"]
    assert "delay" in sig.parameters and sig.return_annotation == "mskstab.Simulation"
    assert "threads" in inspect.signature(mskstab.lk_map).parameters
    run = mskstab.simulate()
    assert repr(run).startswith("mskstab.Simulation(fbff, 251 samples to t = 2.5 s: settled")
    assert repr(mskstab.roots()).startswith("mskstab.RootsAnalysis(stable, spectral abscissa")
    assert type(run).__module__ == "mskstab" and repr(mskstab.Config()).startswith("mskstab.Config(")
    assert pickle.loads(pickle.dumps(run.config)) == run.config


def test_maps_come_back_on_their_grid():
    lk = mskstab.lk_map(overrides=["analysis.grid_spacing=0.02"])
    g = lk.grid("c26")
    assert g.values.shape == (g.y.size, g.x.size)
    inside = ~np.isnan(g.values)
    assert inside.sum() == lk.c26.size  # every point once, NaN elsewhere
    i = np.rint((lk.x[:, 0] - g.x[0]) / 0.02).astype(int)
    j = np.rint((lk.x[:, 1] - g.y[0]) / 0.02).astype(int)
    assert np.array_equal(g.values[j, i], lk.c26)
    assert np.allclose(np.diff(g.x), 0.02) and np.allclose(np.diff(g.y), 0.02)
    b = mskstab.basin(overrides=["basin.grid_spacing=0.08", "basin.min_spacing=0.08", "basin.delay_points=1"])
    m = b.maps[0]
    names = m["convergence_names"]
    assert names == ["converged", "slow", "not_converged"]
    assert [names[k] for k in m["convergence_code"]] == list(m["convergence"])
    gb = b.grid("convergence_code")
    assert (~np.isnan(gb.values)).sum() == len(m["convergence"])
    with pytest.raises(TypeError, match="convergence_code"):
        b.grid("convergence")


def test_data_frames():
    pd = pytest.importorskip("pandas")
    run = mskstab.simulate()
    df = run.to_dataframe()
    assert list(df.columns[:5]) == ["t", "x", "y", "theta1", "theta2"] and len(df) == run.t.size
    assert isinstance(df, pd.DataFrame) and "alpha6" in df.columns


def test_python_m_mskstab_runs_the_command_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "mskstab", "config", "--set", "controller.delay=0.2"],
                         capture_output=True, text=True, check=True, env={**os.environ, "MSKSTAB_CLI": ""})
    assert "delay = 0.2" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "mskstab", "simulate", "--set", "controller.Kp=1"],
                         capture_output=True, text=True, env={**os.environ, "MSKSTAB_CLI": ""})
    assert bad.returncode == 2 and "did you mean" in bad.stderr


def test_config_by_attribute():
    c = mskstab.Config()
    assert c.controller.delay == 0.3 and c.controller.fbff.kp == [12.0, 12.0]
    c.controller.delay = 0.5
    c.controller.fbff.kp = 20
    assert c.controller.delay == 0.5 and c.controller.fbff.kp == [20.0, 20.0]
    assert c == mskstab.Config(overrides=["controller.delay=0.5", "controller.fbff.kp=20"])
    with pytest.raises(mskstab.InputError, match="controller.delay = -1 s"):
        c.controller.delay = -1
    assert c.controller.delay == 0.5  # unchanged by the refused value
    with pytest.raises(AttributeError, match="did you mean controller.delay"):
        c.controller.dealy
    with pytest.raises(AttributeError, match="did you mean"):
        c.controler
    assert "delay" in dir(c.controller) and "controller" in dir(c)
    assert mskstab.simulate(c).outcome.status in ("settled", "not_settled")


def test_names_match_the_files(tmp_path):
    pd = pytest.importorskip("pandas")
    run = mskstab.simulate()
    run.save(tmp_path / "run")
    on_disk = pd.read_csv(tmp_path / "run" / "trajectory.csv")
    assert [c.split(" [")[0] for c in on_disk.columns] == list(run.to_dataframe().columns)
    assert run.outcome.max_error_last_0_5s == run.summary["max_error_last_0_5s"]


def test_stubs_are_current():
    import ast
    import pathlib
    root = pathlib.Path(__file__).resolve().parents[2]
    generated = subprocess.run([sys.executable, str(root / "python" / "tools" / "stubgen.py")], capture_output=True,
                               text=True, check=True).stdout
    ast.parse(generated)
    checked_in = (root / "python" / "mskstab" / "__init__.pyi").read_text()
    assert checked_in == generated, ("python/mskstab/__init__.pyi is stale: regenerate it with "
                                     "python/tools/stubgen.py > python/mskstab/__init__.pyi")
    for name in mskstab.__all__:
        if not name.startswith("__"):
            assert re.search(rf"^(class |def ){name}\b|^{name}\b|import {name} as", generated, re.M), name


def test_pareto_points_say_what_was_reached_and_figures_in_formats(tmp_path):
    front = mskstab.pareto(overrides=["design.pareto_points=2", "design.nlopt.max_evaluations=10",
                                      "design.nlopt.local_evaluations=5"])
    assert front.converged.dtype == bool and len(front.status) == 2
    assert all(s in ("converged_locally", "budget_exhausted", "stopped", "infeasible", "failed") for s in front.status)
    assert list(front.converged) == [s == "converged_locally" for s in front.status]
    assert [p["bound_active"] for p in front.summary["points"]] == list(front.bound_active)
    assert "converged locally" in repr(front)
    run = mskstab.simulate()
    run.save(tmp_path / "run", figures=True, format="png,svg", dpi=200)
    assert (tmp_path / "run" / "locus.svg").stat().st_size > 0 and (tmp_path / "run" / "locus.png").exists()
    with pytest.raises(mskstab.InputError, match='format = "gif"'):
        run.save(tmp_path / "bad", figures=True, format="gif")
    assert not (tmp_path / "bad").exists()


def test_review_cases():
    # keys absent by default, arrays of tables, private names, copies
    import copy
    c = mskstab.Config()
    assert c.controller.ff.k_e is None and c.arm.links == []
    c.controller.ff.k_e = [200.0] * 6
    assert c.controller.ff.k_e == [200.0] * 6
    with pytest.raises(AttributeError):
        c.controller._secret
    s = copy.copy(c.controller)
    assert s.delay == 0.3
    links = [{"length": 0.3, "mass": 1.5, "com": [0.15, 0.0], "inertia": 0.011},
             {"length": 0.25, "mass": 1.0, "com": [0.12, 0.0], "inertia": 0.005}]
    d = mskstab.Config(overrides=["arm.preset=two-link-4"])
    assert d.arm.preset == "two-link-4"
    with pytest.raises(mskstab.InputError):  # links without muscles: refused, with the reader's message
        d.arm.links = links
    # numpy values and unicode in shortcuts
    assert mskstab.simulate(clamp=np.bool_(True), delay=np.array(0.3)).outcome.status == "settled"
    with pytest.raises(mskstab.InputError, match="😀"):
        mskstab.simulate(arm="😀")
    # potential maps by name or index
    pm = mskstab.potential_map(overrides=["analysis.target_grid_spacing=0.1"])
    assert "default" in repr(pm)
    g1, g2 = pm.grid("unique_minimum", "default"), pm.grid("unique_minimum", 0)
    assert np.array_equal(g1.values, g2.values, equal_nan=True)
    # a wrong MSKSTAB_CLI is an error, not another program
    bad = subprocess.run([sys.executable, "-m", "mskstab", "config"], capture_output=True, text=True,
                         env={**os.environ, "MSKSTAB_CLI": "/nonexistent/mskstab"})
    assert bad.returncode != 0 and "MSKSTAB_CLI" in bad.stderr


def test_progress_reaches_sys_stderr(capsys):
    mskstab.lk_map(overrides=["analysis.grid_spacing=0.02"], progress=True)
    err = capsys.readouterr().err
    assert "lk-map: " in err and "done in" in err  # written through sys.stderr, which notebooks show
    mskstab.lk_map(overrides=["analysis.grid_spacing=0.02"])
    assert capsys.readouterr().err == ""


def _same(a, b, where="result"):
    """a (live) and b (restored) hold equal data: arrays bitwise (NaN where NaN), dicts, lists."""
    if isinstance(b, mskstab.Detached):
        assert type(b).__name__ == type(a).__name__ and repr(b) == repr(a), where
        for k in dir(type(a)):
            if isinstance(getattr(type(a), k), property):
                _same(getattr(a, k), getattr(b, k), f"{where}.{k}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), where
    else:
        assert a == b, where


def _files(d):
    return {p.relative_to(d): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_every_result_pickles_with_its_data_and_files(tmp_path):
    small = {"basin": ["basin.grid_spacing=0.08", "basin.min_spacing=0.08", "basin.delay_points=1"],
             "tune": ["design.nlopt.max_evaluations=12", "design.nlopt.local_evaluations=0"],
             "tune_schedule": ["design.nlopt.max_evaluations=12", "design.nlopt.local_evaluations=0"],
             "pareto": ["design.pareto_points=2", "design.nlopt.max_evaluations=10",
                        "design.nlopt.local_evaluations=0"],
             "chart": ["analysis.chart_points=5"], "potential_map": ["analysis.target_grid_spacing=0.1"]}
    for name in mskstab.ANALYSES:
        if name == "inspect":
            continue
        live = getattr(mskstab, name)(overrides=small.get(name, []))
        back = pickle.loads(pickle.dumps(live))
        assert isinstance(back, mskstab.Detached) and not isinstance(live, mskstab.Detached), name
        _same(live, back, name)
        live.save(tmp_path / name / "live")
        back.save(tmp_path / name / "back")
        assert _files(tmp_path / name / "live") == _files(tmp_path / name / "back"), name
        assert pickle.loads(pickle.dumps(back)).__dict__.keys() == back.__dict__.keys()
    lk = mskstab.lk_map()
    assert np.array_equal(lk.grid("delta").values, pickle.loads(pickle.dumps(lk)).grid("delta").values, equal_nan=True)
    run = mskstab.simulate()
    back = pickle.loads(pickle.dumps(run))
    assert back.outcome.to_dict() == run.outcome.to_dict()
    back.save(tmp_path / "figures", figures=True, format="svg")
    assert (tmp_path / "figures" / "locus.svg").stat().st_size > 0


def _delayed_run(delay):
    return mskstab.simulate(delay=delay)


def test_results_come_back_from_worker_processes():
    import multiprocessing
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        runs = pool.map(_delayed_run, [0.1, 0.3])
    for d, r in zip([0.1, 0.3], runs):
        assert np.array_equal(r.x, mskstab.simulate(delay=d).x) and r.config.controller.delay == d


def test_planar_arm_evaluates_the_models_formulas():
    paper = mskstab.planar_arm()
    ins = mskstab.inspect()
    th = ins["theta_d"]
    for key, f in (("J", "jacobian"), ("W", "muscle_jacobian"), ("M", "mass_matrix"), ("x_d", "end_point"),
                   ("q_d", "muscle_lengths")):  # the chain against the paper's closed forms
        assert np.allclose(getattr(paper, f)(th), ins[key], rtol=0, atol=1e-14), key
    assert np.allclose(paper.reaching_posture(ins["x_d"]), th, rtol=0, atol=1e-12)
    arm = mskstab.planar_arm(overrides=['arm.preset="three-link-10"'])
    assert (arm.joints, arm.muscle_count, len(arm.muscle_names), len(arm.links)) == (3, 10, 10, 3)
    t = arm.reaching_posture([0.3, 0.4])
    assert np.allclose(arm.end_point(t), [0.3, 0.4], rtol=0, atol=1e-12)
    h = 1e-6  # J = dx/dtheta and W = -(dq/dtheta)^T against central differences
    fd_x = np.column_stack([(arm.end_point(t + h * e) - arm.end_point(t - h * e)) / (2 * h) for e in np.eye(3)])
    fd_q = np.column_stack([(arm.muscle_lengths(t + h * e) - arm.muscle_lengths(t - h * e)) / (2 * h)
                            for e in np.eye(3)])
    assert np.allclose(arm.jacobian(t), fd_x, rtol=0, atol=1e-8)
    assert np.allclose(arm.muscle_jacobian(t), -fd_q.T, rtol=0, atol=1e-8)
    M = arm.mass_matrix(t)
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
    back = pickle.loads(pickle.dumps(arm))
    assert repr(back) == repr(arm) and np.array_equal(back.muscle_jacobian(t), arm.muscle_jacobian(t))
    with pytest.raises(mskstab.InputError, match=r"theta has 2 entries \(1, 2\); it must be 3 finite joint angles"):
        arm.jacobian([1, 2])
    with pytest.raises(mskstab.InputError, match="beyond the arm's reach"):
        arm.reaching_posture([3, 3])
