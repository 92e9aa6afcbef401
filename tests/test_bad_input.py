"""Bad input: one clear message naming the file and the key or line, exit status 2."""
import subprocess
import sys
from pathlib import Path

import pytest
from dataclasses import dataclass

from mlmp_brian.cli import main
from mlmp_brian.resources import networks_dir

ONE_JOINT = (networks_dir() / "one_joint.toml").read_text()


@dataclass
class Result:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def mlmp(capsys):
    """Run the ``mlmp`` command in this process (as the console script does)."""
    def run(*args):
        try:
            code = main(list(args))
        except SystemExit as exc:      # argparse's own errors
            code = exc.code
        out, err = capsys.readouterr()
        return Result(code, out, err)
    return run


def mlmp_subprocess(*args):
    return subprocess.run([sys.executable, "-m", "mlmp_brian", *args], capture_output=True,
                          text=True, timeout=300)


def write_network(tmp_path, text, name="net.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def check_error(res, *needles):
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    err = res.stderr.strip().splitlines()
    assert len(err) == 1, res.stderr          # one message, not a traceback
    for n in needles:
        assert n in err[0], (n, err[0])
    return err[0]


def test_unknown_key_in_network_file(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT.replace("M = 5 ", "M = 5\ngain = 3 "))
    check_error(mlmp("network", "check", str(p)), str(p), "joints.joint.gain", "unknown key")


def test_unknown_top_level_section(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT + "\n[extras]\nx = 1\n")
    check_error(mlmp("network", "check", str(p)), str(p), "extras")


def test_parameter_with_wrong_unit(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT.replace('tau_m = "0.1 second"', 'tau_m = "0.1 mV"'))
    check_error(mlmp("network", "check", str(p)), str(p), "parameters.RG.tau_m", "second")


def test_parameter_without_unit_in_file_is_ambiguous(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT.replace('tau_m = "0.1 second"', "tau_m = 50"))
    check_error(mlmp("network", "check", str(p)), "parameters.RG.tau_m", "wrong unit")


def test_unknown_parameter(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT.replace("sigma_f = 1.5", "sigma_ff = 1.5"))
    check_error(mlmp("network", "check", str(p)), "parameters.RG.sigma_ff", "unknown parameter")


def test_equation_that_does_not_parse(tmp_path, mlmp):
    eqs = (networks_dir() / "equations" / "rowat_selverston.eqs").read_text()
    broken = eqs.replace("dq/dt = (-q + q_inf) / tau_s : 1", "dq/dt = (-q + q_inf / tau_s : 1")
    assert broken != eqs
    (tmp_path / "broken.eqs").write_text(broken)
    p = write_network(tmp_path, ONE_JOINT.replace('RG = "rowat_selverston"', 'RG = "broken.eqs"'))
    msg = check_error(mlmp("network", "check", str(p)), "broken.eqs", "do not parse")
    lineno = broken.splitlines().index(
        next(l for l in broken.splitlines() if l.startswith("dq/dt"))) + 1
    assert f"line {lineno}" in msg


def test_equation_with_undeclared_name(tmp_path, mlmp):
    eqs = (networks_dir() / "equations" / "rowat_selverston.eqs").read_text()
    (tmp_path / "undeclared.eqs").write_text(eqs.replace("/ tau_s : 1", "/ tau_slow : 1"))
    p = write_network(tmp_path, ONE_JOINT.replace('RG = "rowat_selverston"',
                                                  'RG = "undeclared.eqs"'))
    check_error(mlmp("network", "check", str(p), "--build"), "undeclared.eqs", "tau_slow")


def test_missing_equation_file(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT.replace('RG = "rowat_selverston"', 'RG = "nowhere.eqs"'))
    check_error(mlmp("network", "check", str(p)), str(p), "populations.RG", "nowhere.eqs",
                "not found")


def test_malformed_toml(tmp_path, mlmp):
    p = write_network(tmp_path, ONE_JOINT.replace("[joints.joint]", "[joints.joint"))
    check_error(mlmp("network", "check", str(p)), str(p), "not valid TOML")


def test_cell_unknown_parameter_and_wrong_unit(mlmp):
    check_error(mlmp("cell", "--param", "sigma_x=1", "--duration", "1"), "sigma_x",
                "unknown parameter")
    check_error(mlmp("cell", "--param", "tau_m=5 mV", "--duration", "1"), "tau_m", "second")
    check_error(mlmp("cell", "--pulse", "1:0.5:1", "--duration", "1"), "--pulse")


def test_cell_time_constant_zero_is_one_line_and_writes_nothing(tmp_path, mlmp):
    """tau_m = 0 would divide by zero inside Brian2 (a traceback, exit 1)."""
    out = tmp_path / "t.csv"
    msg = check_error(mlmp("cell", "--param", "tau_m=0", "--duration", "2", "--out", str(out)),
                      "--param", "tau_m", "time constant > 0 s")
    assert msg == "mlmp cell: error: --param: tau_m: expected a time constant > 0 s, got 0 s"
    check_error(mlmp("cell", "--param", "tau_s=-5 ms", "--duration", "2"), "tau_s", "> 0 s")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [
    ["walk", "--duration", "1", "--out", "/proc/x"],
    ["walk", "--duration", "1", "--out", "/proc"],
    ["cell", "--duration", "2", "--out", "/proc/x/t.csv"],
    ["figure", "fig3", "--quick", "--out", "/proc/x"],
    ["network", "draw", "one_joint", "--out", "/proc/x/a.png"],
])
def test_output_that_cannot_be_written_is_one_line_before_any_run(command, mlmp):
    """An --out that cannot be created or written is found before the simulation
    (FileNotFoundError after the run, exit 1, before)."""
    check_error(mlmp(*command), "--out", "expected a folder that can be created and written")
    assert not Path("/proc/x").exists()


def test_network_drawing_needs_an_image_name(tmp_path, mlmp):
    out = tmp_path / "circuit.txt"
    check_error(mlmp("network", "draw", "one_joint", "--out", str(out)), "--out", ".png or .svg")
    assert not out.exists()


def test_output_folder_leaves_nothing_behind_when_it_fails(tmp_path):
    """Folders made for an --out that then cannot be used are removed again."""
    from mlmp_brian.errors import InputError
    from mlmp_brian.provenance import output_file, output_folder
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="--out: .*exists and is not a folder"):
        output_folder(tmp_path / "file")
    with pytest.raises(InputError, match="--out: cannot create"):
        output_folder(tmp_path / "file" / "a" / "b")
    with pytest.raises(InputError, match="is a folder; expected a file name"):
        output_file(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
    made = output_folder(tmp_path / "new" / "deep")
    assert made.is_dir()


def test_exit_status_2_from_the_console_command():
    res = mlmp_subprocess("cell", "--param", "sigma_x=1", "--duration", "1")
    check_error(res, "sigma_x", "unknown parameter")


def test_an_error_stays_one_line_when_brians_cache_is_over_its_limit(tmp_path):
    """Brian2 logs an INFO notice as it is imported when its code cache is larger
    than codegen.max_cache_dir_size (MB); a user's cache grows past the default 1 GB.
    Here a brian_preferences file in the working folder points the cache at a 2 MB
    folder with a 1 MB limit: the error is still the one line."""
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "filler.bin").write_bytes(b"\0" * (2 << 20))
    (tmp_path / "brian_preferences").write_text(
        f"codegen.max_cache_dir_size = 1\ncodegen.runtime.cython.cache_dir = '{cache}'\n")
    res = subprocess.run([sys.executable, "-m", "mlmp_brian", "cell", "--param", "sigma_x=1",
                          "--duration", "1"], capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    check_error(res, "sigma_x", "unknown parameter")


def test_every_command_has_help(mlmp):
    res = mlmp_subprocess("--help")
    assert res.returncode == 0
    for cmd in ("cell", "network"):
        assert cmd in res.stdout
        sub = mlmp(cmd, "--help")
        assert sub.returncode == 0, sub.stderr
        assert sub.returncode == 0 and "usage" in sub.stdout


def test_cell_writes_trace_and_summary(tmp_path, mlmp):
    import json
    out = tmp_path / "trace.csv"
    res = mlmp("cell", "--param", "sigma_s=4.6", "--param", "sigma_f=1.5", "--param",
               "tau_m=0.1", "--pulse", "1.0:1.08:1.0", "--duration", "30", "--out", str(out))
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert set(summary) >= {"period_s", "amplitude", "final_V", "final_q"}
    assert 0.5 < summary["period_s"] < 5 and summary["amplitude"] > 1
    header = out.read_text().splitlines()[0]
    assert header == "t,V,q"
    assert len(out.read_text().splitlines()) == 30001
    assert json.loads(Path(str(out) + ".json").read_text())["versions"]["brian2"].startswith("2.9")


def test_empty_synaptic_table(tmp_path, mlmp):
    """A table without synapses would leave the joint's neurons unconnected: an error."""
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "empty.toml").write_text('[table]\ntitle = "nothing"\n')
    p = write_network(tmp_path, ONE_JOINT.replace('table = "table1"', 'table = "empty"'))
    check_error(mlmp("network", "check", str(p)), "empty.toml", "weights", "no synapses")
