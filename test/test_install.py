"""Installed resources are found the ROS way, and every executable and `prosthesis` command works from a colcon
install, a non-editable pip install and the source tree, from any working directory.

The lookup order is :func:`prosthesis_base.config.share_candidates`: the prefix this copy of the code is installed
in, the source tree it runs from, the ament index, ``sys.prefix``. ``ros2 run`` of the colcon install is in
test_ros2cli.py; here the install's executables run directly, with ``install/setup.sh`` sourced.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
import rclpy
from conftest import survivors, wait_for
from rclpy.context import Context
from rclpy.utilities import try_shutdown

from prosthesis_base.errors import ConfigError
from prosthesis_base.ros.runtime import SHUTDOWN_TIMEOUT_S, make_executor

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
BROKEN = ("Traceback", "terminate called", "Fatal Python error")
Start = Callable[[str, list[str], Path], subprocess.Popen[bytes]]


def node_executables() -> dict[str, str]:
    """Every node executable (setup.py's console scripts but the `prosthesis` CLI) -> its node's full name."""
    from importlib.metadata import distribution

    names = sorted(ep.name for ep in distribution("prosthesis_stack").entry_points if ep.group == "console_scripts")
    top = ("sim_clock", "bag_recorder", "bag_player")
    return {name: f"/{name}" if name in top else f"/finger/{name}" for name in names if name != "prosthesis"}


def tiny_bag(path: Path) -> Path:
    from prosthesis_stack.bags.writer import BagWriter, make_qos

    with BagWriter(path) as writer:
        writer.add_topic("/tiny/grasp/command", "std_msgs/msg/Float64", make_qos())
        for stamp in (1, 500_000_000):  # one pass of a loop lasts 0.5 s
            writer.write("/tiny/grasp/command", stamp, b"\x00\x01\x00\x00" + bytes(8))
    return path


def node_args(name: str, fqn: str, tmp: Path) -> list[str]:
    ns = "/finger" if fqn.startswith("/finger/") else "/"
    extra = {"bag_player": ["-p", f"bag:={tmp / 'tiny'}", "-p", "loop:=true"],
             "bag_recorder": ["-p", f"output:={tmp / 'recorded'}"], "sim_clock": []}
    # realtime at 50 Hz: eight processes at once on a shared 2-core machine, and only answering matters here
    return ["--ros-args", "-r", f"__ns:={ns}", *extra.get(name, ["-p", "mode:=realtime", "-p", "update_rate:=50.0"])]


def answers(client: Any, spin: Callable[[], None], attempts: int = 3, timeout: float = 20.0) -> bool:
    """A service call answered. A request sent the moment the server is ready can be lost: Fast DDS matches the
    server's reply writer to this client's reader after its request reader (a discovery race outside the product),
    so a request unanswered for ``timeout`` is sent again, as a service client does."""
    from rcl_interfaces.srv import ListParameters

    for _ in range(attempts):
        future = client.call_async(ListParameters.Request())
        if wait_for(future.done, timeout, spin) and future.result() is not None:
            return True
    return False


def every_node_answers_and_ends_cleanly(start: Start, tmp: Path) -> None:
    """Start every node executable at once; each must answer a parameter service call, and a terminal's Ctrl-C
    (SIGINT to its process group) must end it with exit code 0, no traceback, no abort."""
    from rcl_interfaces.srv import ListParameters

    nodes = node_executables()
    tiny_bag(tmp / "tiny")
    procs = {name: start(name, node_args(name, fqn, tmp), tmp / f"{name}.log") for name, fqn in nodes.items()}
    context = Context()
    rclpy.init(context=context)
    probe = rclpy.create_node("install_probe", context=context)
    executor = make_executor(context)
    executor.add_node(probe)

    def spin() -> None:
        executor.spin_once(timeout_sec=0.05)

    try:
        for name, fqn in nodes.items():
            client = probe.create_client(ListParameters, f"{fqn}/list_parameters")
            assert wait_for(client.service_is_ready, 120.0, spin), f"{name}:\n{(tmp / f'{name}.log').read_text()}"
            assert answers(client, spin), f"{name} answers"
    finally:
        executor.shutdown()
        probe.destroy_node()
        try_shutdown(context=context)
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
    # the native stacks of a node still shutting down as its watchdog's deadline nears: where it hangs, if it does
    wait_for(lambda: all(proc.poll() is not None for proc in procs.values()), SHUTDOWN_TIMEOUT_S - 2.0)
    hung = survivors([proc.pid for proc in procs.values()])
    for name, proc in procs.items():
        code = proc.wait(60)
        text = (tmp / f"{name}.log").read_text(errors="replace")
        assert code == 0 and not any(b in text for b in BROKEN), f"{name}: exit code {code}\n{text}\n{hung}"
    assert (tmp / "recorded" / "metadata.yaml").is_file(), "the recorder closed its bag"


def popen(argv: list[str], log: Path, env: dict[str, str], cwd: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(argv, stdout=log.open("wb"), stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                            cwd=cwd, start_new_session=True)


def bringup_runs_and_stops(argv: list[str], env: dict[str, str], cwd: Path) -> None:
    """``prosthesis bringup`` (its argv) from ``cwd``: every node starts and steps; a Ctrl-C ends all with 0.

    (Not with ``--duration``: the bring-up's /clock watcher can subscribe after a short run already ended, and
    wait for a tick that never comes: reported, bringup.py is not this test's.)"""
    logs = cwd / "logs"
    proc = popen([*argv, "--log-dir", str(logs)], cwd / "bringup.log", env, cwd)
    try:
        clock = logs / "sim_clock.log"
        assert wait_for(lambda: clock.exists() and "stepping" in clock.read_text(), 240.0), (
            (cwd / "bringup.log").read_text())
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(60) == 0, (cwd / "bringup.log").read_text()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    texts = [p.read_text() for p in logs.iterdir()]
    assert len(texts) == 7 and not any(b in text for b in BROKEN for text in texts), "every node of the bring-up ran"


def commands_work(prosthesis: list[str], env: dict[str, str], cwd: Path) -> None:
    """`prosthesis simulate`, `design brake` and `bringup` from ``cwd``."""
    for args, expect in ((["simulate", "--no-progress", "-o", str(cwd / "grasp.png")], "final_state"),
                         (["design", "brake"], "N")):
        out = subprocess.run([*prosthesis, *args], capture_output=True, text=True, timeout=300, env=env, cwd=cwd,
                             check=False)
        assert out.returncode == 0 and expect in out.stdout, f"prosthesis {args[0]}:\n{out.stdout}\n{out.stderr}"
    bringup_runs_and_stops([*prosthesis, "bringup"], env, cwd)


# -- the lookup itself (no ROS) ----------------------------------------------------------------------------


def relocated_config(prefix_tree: Path) -> ModuleType:
    """prosthesis_base/config.py imported from ``prefix_tree`` (as if installed there)."""
    target = prefix_tree / "prosthesis_base" / "config.py"
    target.parent.mkdir(parents=True)
    shutil.copy(ROOT / "prosthesis_base" / "config.py", target)
    spec = importlib.util.spec_from_file_location("relocated_config", target)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_installed_copy_reads_the_presets_of_its_own_prefix(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    site = tmp_path / "prefix" / "lib" / "python3.11" / "site-packages"
    (tmp_path / "prefix" / "share" / "prosthesis_stack" / "config").mkdir(parents=True)
    (tmp_path / "prefix" / "lib" / "prosthesis_stack").mkdir(parents=True)
    other = tmp_path / "other"  # a sourced install of another copy must not win
    (other / "share" / "prosthesis_stack" / "config").mkdir(parents=True)
    (other / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (other / "share" / "ament_index" / "resource_index" / "packages" / "prosthesis_stack").touch()
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(other))
    config = relocated_config(site)
    assert config.config_dir() == tmp_path / "prefix" / "share" / "prosthesis_stack" / "config"
    assert config.executable_dir() == tmp_path / "prefix" / "lib" / "prosthesis_stack", "where ros2 run looks"


@pytest.mark.parametrize("ament_index_python", [True, False], ids=["ament_index_python", "by_hand"])
def test_code_outside_any_prefix_finds_the_package_through_the_ament_index(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ament_index_python: bool) -> None:
    prefix = tmp_path / "install" / "prosthesis_stack"
    (prefix / "share" / "prosthesis_stack" / "config").mkdir(parents=True)
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "prosthesis_stack"
    marker.parent.mkdir(parents=True)
    marker.touch()
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    if not ament_index_python:  # a plain pip install has no ament_index_python
        monkeypatch.setitem(sys.modules, "ament_index_python.packages", None)
    config = relocated_config(tmp_path / "somewhere")
    assert config.config_dir() == prefix / "share" / "prosthesis_stack" / "config"


def test_no_config_folder_anywhere_is_one_error_naming_where_it_looked(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "venv"))
    config = relocated_config(tmp_path / "somewhere")
    with pytest.raises(ConfigError, match=r"looked in .*somewhere.*venv.*source the install"):
        config.config_dir()


# -- every executable and command, from each kind of install, from another working directory -----------------


def sourced(install: Path, argv: list[str]) -> list[str]:
    return ["sh", "-c", '. "$0/setup.sh" && exec "$@"', str(install), *argv]


@pytest.fixture(scope="module")
def pip_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip install .`` (not editable) into a fresh venv. Its dependencies are this venv's (a .pth line makes
    them importable) so the test does not download them again; the package itself is the pip-installed copy."""
    venv = tmp_path_factory.mktemp("pip") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (Path(site) / "deps_from_test_venv.pth").write_text(
        f"import site; site.addsitedir({sysconfig.get_paths()['purelib']!r})\n")
    out = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                          str(ROOT)], capture_output=True, text=True, timeout=600, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
    where = subprocess.run([str(python), "-c", "import prosthesis_base.config as c; print(c.__file__)"],
                           capture_output=True, text=True, check=True, cwd=venv).stdout
    assert where.startswith(site), f"the pip-installed copy is the one imported: {where}"
    return venv


@pytest.fixture
def elsewhere(tmp_path: Path) -> Iterator[Path]:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    yield cwd


@pytest.mark.graph
@pytest.mark.slow
def test_every_node_of_a_colcon_install_runs_from_another_directory(
        colcon_install: Path, ros_domain: int, elsewhere: Path) -> None:
    env = dict(os.environ)
    every_node_answers_and_ends_cleanly(lambda name, args, log: popen(
        sourced(colcon_install, [str(colcon_install / "prosthesis_stack" / "lib" / "prosthesis_stack" / name),
                                 *args]), log, env, elsewhere), elsewhere)


@pytest.mark.graph
@pytest.mark.slow
def test_prosthesis_commands_of_a_colcon_install_use_its_presets_and_executables(
        colcon_install: Path, ros_domain: int, elsewhere: Path) -> None:
    lib = colcon_install / "prosthesis_stack" / "lib"
    probe = subprocess.run(sourced(colcon_install, [sys.executable, "-c", "from prosthesis_base.config import "
                                                    "config_dir; from prosthesis_stack.graph import executable; "
                                                    "print(config_dir()); print(executable('brake')[0])"]),
                           capture_output=True, text=True, cwd=elsewhere, check=True)
    presets, brake = probe.stdout.split()
    assert presets == str(colcon_install / "prosthesis_stack" / "share" / "prosthesis_stack" / "config")
    assert brake == str(lib / "prosthesis_stack" / "brake"), "the bring-up starts the install's executables"
    commands_work(sourced(colcon_install, [str(lib / "prosthesis_stack" / "prosthesis")]), dict(os.environ), elsewhere)


@pytest.mark.graph
@pytest.mark.slow
def test_every_node_and_command_of_a_pip_install_runs_from_another_directory(
        pip_venv: Path, ros_domain: int, elsewhere: Path) -> None:
    env = dict(os.environ)
    bin_dir = pip_venv / "bin"
    every_node_answers_and_ends_cleanly(lambda name, args, log: popen([str(bin_dir / name), *args], log, env,
                                                                      elsewhere), elsewhere)
    (elsewhere / "commands").mkdir()
    commands_work([str(bin_dir / "prosthesis")], env, elsewhere / "commands")


@pytest.mark.graph
@pytest.mark.slow
def test_every_node_and_command_of_the_source_tree_runs_from_another_directory(
        ros_domain: int, elsewhere: Path) -> None:
    env = dict(os.environ)
    every_node_answers_and_ends_cleanly(lambda name, args, log: popen([str(BIN / name), *args], log, env, elsewhere),
                                        elsewhere)
    (elsewhere / "commands").mkdir()
    commands_work([str(BIN / "prosthesis")], env, elsewhere / "commands")
