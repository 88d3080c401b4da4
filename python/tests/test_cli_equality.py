"""The module's results equal the command line's files for the same configuration."""
import csv
import math

import numpy as np

import mskstab
from conftest import read_json, run_cli

SETS = ["controller.delay=0.2", "scenario.t_final=3.0"]


def plain(value):
    """A summary as plain JSON values (numpy arrays as lists, nan as None), like the files."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def without(d, *keys):
    """d without `keys`, at every depth (timings sit in nested maps too)."""
    if isinstance(d, dict):
        return {k: without(v, *keys) for k, v in d.items() if k not in keys}
    if isinstance(d, list):
        return [without(v, *keys) for v in d]
    return d


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]

    def column(cells):
        try:
            return np.array([float(c) if c else math.nan for c in cells])
        except ValueError:
            return np.array(cells)  # a text column (status, controller)

    return {name: column([row[i] for row in body]) for i, name in enumerate(header)}


def sets(values):
    return [a for v in values for a in ("--set", v)]


def test_simulate_equals_cli(cli, tmp_path):
    run_cli(cli, "simulate", "--no-figures", "--out", str(tmp_path / "cli"), *sets(SETS))
    run = mskstab.simulate(overrides=SETS)
    assert plain(run.summary) == read_json(tmp_path / "cli" / "summary.json")
    table = read_csv(tmp_path / "cli" / "trajectory.csv")  # 12 significant digits
    close = dict(rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(run.t, table["t [s]"], **close)
    np.testing.assert_allclose(run.x, np.c_[table["x [m]"], table["y [m]"]], **close)
    np.testing.assert_allclose(run.theta, np.c_[table["theta1 [rad]"], table["theta2 [rad]"]], **close)
    np.testing.assert_allclose(run.thetadot, np.c_[table["dtheta1 [rad/s]"], table["dtheta2 [rad/s]"]], **close)
    np.testing.assert_allclose(run.alpha, np.c_[[table[f"alpha{i} [N]"] for i in range(1, 7)]].T, **close)
    o = run.outcome
    s = run.summary
    assert o.status == s["status"] == "settled"
    assert o.settling_time_1mm == s["settling_time_1mm"]
    assert o.peak_tension == s["peak_tension"]


def test_save_writes_the_cli_files(cli, tmp_path):
    run_cli(cli, "simulate", "--no-figures", "--controller", "ff", "--out", str(tmp_path / "cli"), *sets(SETS))
    mskstab.simulate(overrides=SETS, controller="ff").save(tmp_path / "py")
    for name in ["trajectory.csv", "summary.json", ".mskstab-output"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == sorted(p.name for p in (tmp_path / "cli").iterdir())


def test_roots_equal_cli(cli, tmp_path):
    for controller in ["fbff", "fb"]:
        out = tmp_path / controller
        run_cli(cli, "roots", "--controller", controller, "--out", str(out), *sets(SETS))
        r = mskstab.roots(overrides=SETS, controller=controller)
        file = read_json(out / "roots.json")
        assert plain(r.summary) == file
        assert r.verdict == file["verdict"]
        assert r.spectral_abscissa == file["spectral_abscissa"]
        assert r.roots.dtype == np.complex128 and r.roots.shape == (file["count"] if "count" in file else len(r.roots),)


def test_lk_map_equals_cli(cli, tmp_path):
    s = SETS + ["analysis.grid_spacing=0.02", "analysis.chart_points=11"]
    run_cli(cli, "lk-map", "--no-figures", "--threads", "2", "--out", str(tmp_path), *sets(s))
    lk = mskstab.lk_map(overrides=s, threads=1)
    assert plain(lk.summary) == without(read_json(tmp_path / "summary.json"), "version")
    table = read_csv(tmp_path / "lk_map.csv")
    np.testing.assert_allclose(lk.x, np.c_[table["x [m]"], table["y [m]"]], rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(lk.c26, table["c26 [N/m]"], rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(lk.max_delay, table["max_delay [s]"], rtol=1e-11, atol=1e-13)
    gains = read_csv(tmp_path / "lk_gains.csv")
    assert lk.lk_target.shape == (len(lk.kv), len(lk.kp)) == (11, 11)
    np.testing.assert_array_equal(lk.lk_target.ravel(), gains["lk_target [1]"] == 1)


def test_basin_equals_cli(cli, tmp_path):
    s = ["basin.delay_points=2", "basin.delay_range=[0.2, 0.6]", "basin.grid_spacing=0.08",
         "basin.min_spacing=0.04", "basin.t_final=3", "basin.margin_resolution=0.1"]
    run_cli(cli, "basin", "--no-figures", "--threads", "2", "--out", str(tmp_path), *sets(s))
    b = mskstab.basin(overrides=s, threads=2)
    timing = ("wall_time", "runs_per_second", "version")
    assert without(plain(b.summary), *timing) == without(read_json(tmp_path / "summary.json"), *timing)
    table = read_csv(tmp_path / "basin.csv")
    maps = b.maps + b.bisection_maps
    assert table["map"].tolist() == sum(([role] * len(m["x"]) for role, ms in (("sweep", b.maps),
                                         ("bisection", b.bisection_maps)) for m in ms), [])
    x = np.concatenate([m["x"] for m in maps])
    np.testing.assert_allclose(x, np.c_[table["x [m]"], table["y [m]"]], rtol=1e-11, atol=1e-13)
    np.testing.assert_array_equal(np.concatenate([m["convergence"] for m in maps]), table["convergence"])
    np.testing.assert_array_equal(np.concatenate([m["status_at_t_final"] for m in maps]), table["status_at_t_final"])
    assert [m["delay"] for m in b.maps] == [0.2, 0.6]


def test_chart_and_potential_equal_cli(cli, tmp_path):
    s = SETS + ["analysis.chart_points=4", "analysis.grid_spacing=0.05"]
    run_cli(cli, "chart", "--no-figures", "--out", str(tmp_path / "chart"), *sets(s))
    c = mskstab.chart(overrides=s)
    assert plain(c.summary) == without(read_json(tmp_path / "chart" / "summary.json"), "version")
    table = read_csv(tmp_path / "chart" / "chart_gains_fbff.csv")
    g = c.fbff["gains"]
    assert g["spectral_abscissa"].shape == (4, 4)
    np.testing.assert_allclose(g["spectral_abscissa"].ravel(), table["spectral_abscissa [1/s]"], rtol=1e-11)
    run_cli(cli, "potential", "--no-figures", "--out", str(tmp_path / "pot"), *sets(SETS))
    p = mskstab.potential(overrides=SETS)
    assert plain(p.summary) == without(read_json(tmp_path / "pot" / "potential.json"), "version")
