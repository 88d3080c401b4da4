"""Bad input raises mskstab.InputError (a ValueError) with the command line's message."""
import pytest

import mskstab
from conftest import run_cli


def cli_error(cli, *args):
    r = run_cli(cli, *args, check=False)
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert line.startswith("error: "), line
    return line[len("error: "):]


def test_input_error_is_a_value_error():
    assert issubclass(mskstab.InputError, ValueError)


@pytest.mark.parametrize("assignment", ["controller.delay=-1", "controller.dealy=0.2", "arm.m1=nan",
                                        "scenario.x_d=[2.0, 2.0]", "solver.max_steps=4294967298",
                                        "controller.kind=pid", "analysis=3"])
def test_override_messages_equal_cli(cli, assignment):
    message = cli_error(cli, "simulate", "--no-figures", "--out", "/nonexistent/never", "--set", assignment)
    with pytest.raises(mskstab.InputError) as e:
        mskstab.simulate(overrides=[assignment])
    assert str(e.value) == message
    if "x_d" in assignment:
        return  # a reachable target is a rule of the scenario (build_scenario), not of the configuration
    with pytest.raises(mskstab.InputError) as e:
        mskstab.Config(overrides=[assignment])
    assert str(e.value) == message


def test_dict_messages_equal_cli(cli):
    cases = [({"controller": {"delay": -1}}, "controller.delay=-1"),
             ({"controller.delay": -1}, "controller.delay=-1"),
             ({"controller": {"dealy": 0.2}}, "controller.dealy=0.2"),
             ({"scenario": {"x_d": [2.0, 2.0]}}, "scenario.x_d=[2.0, 2.0]")]
    for d, assignment in cases:
        message = cli_error(cli, "roots", "--out", "/nonexistent/never", "--set", assignment)
        with pytest.raises(mskstab.InputError) as e:
            mskstab.roots(d)
        assert str(e.value) == message, d


def test_file_and_toml_errors(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\ndelay = = 1\n")
    message = cli_error(cli, "config", "--config", str(bad))
    with pytest.raises(mskstab.InputError) as e:
        mskstab.Config(str(bad))
    assert str(e.value) == message
    with pytest.raises(mskstab.InputError, match="line 2"):
        mskstab.Config.from_toml("[controller]\ndelay = = 1\n")
    with pytest.raises(mskstab.InputError, match="cannot be read"):
        mskstab.Config.from_file(tmp_path / "missing.toml")


def test_other_bad_input():
    with pytest.raises(mskstab.InputError, match="controller"):
        mskstab.simulate(controller="pid")
    with pytest.raises(mskstab.InputError, match="controller.delay"):
        mskstab.simulate({"controller": {"delay": object()}})
    with pytest.raises(mskstab.InputError):
        mskstab.lk_map(threads=5000)
    with pytest.raises(mskstab.InputError, match="theta or x"):
        mskstab.inspect(theta=(0.1, 1.0), x=(0.1, 0.3))
    with pytest.raises(mskstab.InputError, match="reach"):
        mskstab.inspect(x=(3.0, 3.0))
    with pytest.raises(TypeError):
        mskstab.simulate(42)


def test_save_refuses_a_foreign_directory(tmp_path):
    (tmp_path / "mine.txt").write_text("my own file")
    with pytest.raises(mskstab.InputError, match="--out"):
        mskstab.roots().save(tmp_path)
    assert (tmp_path / "mine.txt").read_text() == "my own file"


def test_unstable_run_is_a_result():
    run = mskstab.simulate(overrides=["controller.delay=1.2"], controller="fb")
    assert run.outcome.status in ("diverged", "not_settled")


def test_huge_numbers_are_refused_with_the_key():
    with pytest.raises(mskstab.InputError, match=r"solver.max_steps = 1e\+30; it must be a whole number"):
        mskstab.Config({"solver": {"max_steps": 10**30}})
    with pytest.raises(mskstab.InputError, match="controller.delay"):
        mskstab.Config({"controller": {"delay": 10**400}})


def test_generated_dicts_never_crash():
    """Seeded generated configurations: each gives a Config or raises InputError, nothing else."""
    import math
    import random

    import numpy as np

    rng = random.Random(14)
    paper = mskstab.Config().to_dict()
    keys = [(s, k) for s, table in paper.items() if isinstance(table, dict) for k in table]
    values = [0, -1, 1, 2**63, 10**20, 0.5, -1e-300, math.nan, math.inf, -math.inf, True, "", "fb", "x" * 500,
              "\x00\n", [], [1], [1.0, 2.0], [[0.1, 0.2]], [{}], {}, {"a": 1}, None, np.float64(0.3), np.arange(2),
              np.int64(3), (0.1, 0.2), [0.2, "a"]]
    outcomes = {"ok": 0, "refused": 0}
    for _ in range(400):
        d = {}
        for _ in range(rng.randint(1, 4)):
            section, key = rng.choice(keys)
            value = rng.choice(values)
            if rng.random() < 0.1:
                d[section] = value  # a whole section replaced
            else:
                d.setdefault(section, {}) if isinstance(d.get(section, {}), dict) else None
                if isinstance(d.get(section), dict):
                    d[section][key if rng.random() < 0.9 else key + "_"] = value
        try:
            mskstab.Config(d)
            outcomes["ok"] += 1
        except mskstab.InputError as e:
            assert str(e) and "\n" not in str(e)
            outcomes["refused"] += 1
    assert outcomes["ok"] > 0 and outcomes["refused"] > 0, outcomes


def test_values_nested_without_end_are_refused():
    looped = []
    looped.append(looped)
    table = {}
    table["a"] = table
    for d in ({"scenario": {"x_d": looped}}, {"controller": table}):
        with pytest.raises(mskstab.InputError, match="nested deeper than 32 levels"):
            mskstab.Config(d)

    class Loops:  # tolist() returning itself: read once, then refused
        def tolist(self):
            return self
    with pytest.raises(mskstab.InputError, match="scenario.x_d"):
        mskstab.Config({"scenario": {"x_d": Loops()}})


def test_inspect_refuses_non_finite_angles_and_points():
    with pytest.raises(mskstab.InputError, match="theta = .*two finite numbers"):
        mskstab.inspect(theta=[float("nan"), 0.0])
    with pytest.raises(mskstab.InputError, match="x = .*two finite numbers"):
        mskstab.inspect(x=[float("inf"), 0.2])


def test_threads_out_of_range_name_the_rule():
    for bad in (-1, 5000):
        with pytest.raises(mskstab.InputError, match=r"threads = .*it must lie in \[0, 1024\]"):
            mskstab.lk_map(overrides=["analysis.grid_spacing=0.1"], threads=bad)


def test_a_config_compares_with_anything_and_copies():
    import copy
    import pickle
    c = mskstab.Config(overrides=["controller.delay=0.2"])
    assert (c == None) is False  # noqa: E711
    assert c in [None, c]
    assert copy.deepcopy(c) == c and copy.copy(c) == c
    assert pickle.loads(pickle.dumps(c)) == c


# Issue 25: deep nesting killed the interpreter ("Fatal Python error: Segmentation fault"), by every
# path a configuration takes. Each call runs in a child interpreter, so that a crash fails the test
# instead of ending the suite.
DEEP_CALLS = [
    "mskstab.simulate({'a.' * 60000 + 'b': 1})",
    "mskstab.Config.from_toml('a.' * 100000 + 'b=1')",
    "mskstab.simulate(overrides=['a.' * 200000 + 'b=1'])",
    "mskstab.Config.from_toml('[' + 'a.' * 100000 + 'b]')",
    "mskstab.Config.from_toml('x = ' + '{a = ' * 100000 + '1' + '}' * 100000)",
    "mskstab.Config.from_toml('x = ' + '[' * 100000 + ']' * 100000)",
    "mskstab.Config(overrides=['x=' + '[' * 100000 + ']' * 100000])",
    "d = {}\nfor _ in range(100000): d = {'a': d}\nmskstab.Config(d)",
    "l = []\nfor _ in range(100000): l = [l]\nmskstab.Config({'x': l})",
    "mskstab.Config({'a': {'a.' * 20 + 'b': {'a.' * 20: 1}}})",
]


@pytest.mark.parametrize("call", DEEP_CALLS)
def test_deep_nesting_raises_input_error_by_every_path(call, tmp_path):
    import subprocess
    import sys
    code = ("import mskstab\ntry:\n" + "".join(f"    {line}\n" for line in call.split("\n")) +
            "except mskstab.InputError as e:\n    print('InputError:', e)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "InputError:" in r.stdout and "nest" in r.stdout, r.stdout[-2000:]


def test_deep_config_file_raises_input_error(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a." * 60000 + "b = 1\n")
    with pytest.raises(mskstab.InputError, match="nested deeper than 32 levels"):
        mskstab.Config(str(deep))


# Issue 25: a lone surrogate raised RuntimeError ("Unable to cast Python instance to C++ type").
def test_a_lone_surrogate_is_an_input_error():
    with pytest.raises(mskstab.InputError, match=r"controller.delay = '\\ud800'; it is not valid text"):
        mskstab.simulate({"controller": {"delay": "\ud800"}})
    with pytest.raises(mskstab.InputError, match="not valid text"):
        mskstab.Config({"controller": {"\udc80": 1}})


def test_old_keys_warn_naming_the_new_one_and_read_as_it(cli):
    # Issue 26: a key renamed since 0.1 still reads, with a FutureWarning (Python) or a warning line
    # on stderr (command line) that names the new key.
    with pytest.warns(FutureWarning, match=r"controller\.type is an old name .* of controller\.kind"):
        old = mskstab.Config(overrides=["controller.type=fb", "controller.fb.Kp=[50, 60]"])
    assert old.to_toml() == mskstab.Config(overrides=["controller.kind=fb", "controller.fb.kp=[50, 60]"]).to_toml()
    with pytest.warns(FutureWarning, match=r"design\.force is an old name .* of force_design"):
        mskstab.Config({"design": {"force": {"kappa": 2.0}}})
    r = run_cli(cli, "config", "--set", "analysis.root_count=5")
    assert "warning: analysis.root_count is an old name (mskstab 0.1) of analysis.roots.count" in r.stderr
    assert "\n[analysis.roots]" in r.stdout and "count = 5 " in r.stdout
    # The result classes carry their C++ names; the 0.1 names are aliases for one release.
    assert mskstab.Roots is mskstab.RootsAnalysis and mskstab.Basin is mskstab.BasinAnalysis
