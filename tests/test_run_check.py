"""``parapose run --check``: what it checks beyond the file without opening a driver (addresses,
ports, baud rates, the serial device, a Python driver's file, module, class and methods), each refusal
naming the run-file key; and every "did you mean" of a run file naming a key that exists."""

from __future__ import annotations

import os
import re
import socket
import sys
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from parapose.cli.main import main
from parapose.errors import ScenarioError
from parapose.run import load_run_file, load_run_string
from parapose.run.file import check_drivers, split_address

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

BASE: dict[str, Any] = {
    "robot": {"model": "thesis"},
    "controller": {"use": "thesis-pi"},
    "trajectory": {"thesis": "thesis-experiment", "duration_s": 1.0},
    "tracker": {"kind": "udp", "bind": "127.0.0.1:0"},
    "actuators": {"kind": "udp", "robot": "127.0.0.1:9100", "bind": "127.0.0.1:0"},
}


def _document(**tables: dict[str, Any]) -> dict[str, Any]:
    return {**BASE, **tables}


def _write(tmp_path: Path, document: dict[str, Any]) -> Path:
    path = tmp_path / "run.toml"
    path.write_text(tomli_w.dumps(document), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("tables", "field", "code"),
    [
        ({"actuators": {"kind": "udp", "robot": "127.0.0.1"}}, "actuators.robot", "bad_address"),
        ({"actuators": {"kind": "udp", "robot": "127.0.0.1:0"}}, "actuators.robot", "bad_address"),
        ({"actuators": {"kind": "udp", "robot": "127.0.0.1:70000"}}, "actuators.robot", "bad_address"),
        ({"actuators": {"kind": "udp", "robot": ":9100"}}, "actuators.robot", "bad_address"),
        ({"actuators": {"kind": "udp", "robot": "::1:9100"}}, "actuators.robot", "bad_address"),
        ({"actuators": {"kind": "udp", "bind": "0.0.0.0:x"}}, "actuators.bind", "bad_address"),
        ({"tracker": {"kind": "udp", "bind": "0.0.0.0:65536"}}, "tracker.bind", "bad_address"),
        (
            {"tracker": {"kind": "serial", "device": "/dev/null", "baud": 12345}},
            "tracker.baud",
            "out_of_range",
        ),
        (
            {"tracker": {"kind": "serial", "device": "/dev/null", "baud": 9600}},
            "tracker.baud",
            "out_of_range",
        ),
        ({"tracker": {"kind": "serial", "device": " "}}, "tracker.device", "wrong_type"),
        ({"actuators": {"kind": "python", "driver": "x.py:"}}, "actuators.driver", "wrong_type"),
        ({"actuators": {"kind": "python", "driver": ":Class"}}, "actuators.driver", "wrong_type"),
    ],
)
def test_the_file_reader_refuses_bad_addresses_ports_and_baud_rates(
    tables: dict[str, Any], field: str, code: str
) -> None:
    with pytest.raises(ScenarioError) as caught:
        load_run_string(tomli_w.dumps(_document(**tables)))
    assert (caught.value.field, caught.value.code) == (field, code), str(caught.value)


def test_addresses_split_into_host_and_port() -> None:
    assert split_address("127.0.0.1:9100") == ("127.0.0.1", 9100)
    assert split_address("[::1]:9100") == ("::1", 9100)
    assert split_address("robot.local:1") == ("robot.local", 1)
    assert split_address("::1:9100") is None and split_address("9100") is None


DRIVER_OK = """
class Driver:
    def __init__(self, **options):
        pass
    def read_state(self, timeout_s):
        return None
    def exchange(self, sequence, mode, values, timeout_s):
        return None
"""


@pytest.mark.parametrize(
    ("source", "driver", "fragment"),
    [
        (None, "missing.py:Driver", "no such file"),
        ("raise RuntimeError('no card')\n", "d.py:Driver", "does not import (RuntimeError: no card)"),
        ("import not_a_module_anywhere\n", "d.py:Driver", "does not import (ModuleNotFoundError"),
        (DRIVER_OK, "d.py:Other", "has no class Other"),
        (
            "class Driver:\n    def read_state(self, t):\n        pass\n",
            "d.py:Driver",
            "no method exchange()",
        ),
        (None, "no_such_package_for_parapose.sub:Driver", "does not import"),
    ],
)
def test_check_refuses_a_python_driver_that_would_not_load(
    tmp_path: Path, source: str | None, driver: str, fragment: str
) -> None:
    if source is not None:
        (tmp_path / "d.py").write_text(source, encoding="utf-8")
    path = _write(tmp_path, _document(actuators={"kind": "python", "driver": driver}))
    run = load_run_file(path)
    with pytest.raises(ScenarioError) as caught:
        check_drivers(run)
    assert (caught.value.field, caught.value.code) == ("actuators.driver", "driver_unavailable")
    assert fragment in str(caught.value)


def test_check_accepts_a_driver_that_loads_without_building_it(tmp_path: Path) -> None:
    (tmp_path / "d.py").write_text(DRIVER_OK + "    def __new__(cls, **o):\n        raise SystemExit\n")
    run = load_run_file(_write(tmp_path, _document(actuators={"kind": "python", "driver": "d.py:Driver"})))
    check_drivers(run)  # the class is not instantiated: the constructor may open hardware


@pytest.mark.parametrize(
    ("device", "fragment"),
    [("/dev/parapose-no-such-port", "No such file"), ("__directory__", "not a character device")],
)
def test_check_refuses_a_missing_or_non_character_serial_device(
    tmp_path: Path, device: str, fragment: str
) -> None:
    device = str(tmp_path) if device == "__directory__" else device
    run = load_run_file(_write(tmp_path, _document(tracker={"kind": "serial", "device": device})))
    with pytest.raises(ScenarioError) as caught:
        check_drivers(run)
    assert (caught.value.field, caught.value.code) == ("tracker.device", "tracker_unavailable")
    assert fragment in str(caught.value)


def test_check_accepts_a_pty(tmp_path: Path) -> None:
    master, slave = os.openpty()
    try:
        run = load_run_file(
            _write(tmp_path, _document(tracker={"kind": "serial", "device": os.ttyname(slave)}))
        )
        check_drivers(run)
    finally:
        os.close(master)
        os.close(slave)


def test_check_refuses_an_address_that_does_not_resolve(tmp_path: Path, monkeypatch) -> None:
    resolve = socket.getaddrinfo

    def no_name(host: str, *args: Any, **kwargs: Any) -> Any:
        if host.endswith(".invalid"):
            raise socket.gaierror(socket.EAI_NONAME, "Name or service not known")
        return resolve(host, *args, **kwargs)

    run = load_run_file(_write(tmp_path, _document(actuators={"kind": "udp", "robot": "robot.invalid:9100"})))
    monkeypatch.setattr(socket, "getaddrinfo", no_name)  # no DNS traffic from the tests
    with pytest.raises(ScenarioError) as caught:
        check_drivers(run)
    assert (caught.value.field, caught.value.code) == ("actuators.robot", "bad_address")
    assert "does not resolve" in str(caught.value)


def test_parapose_run_check_names_the_key_in_one_line(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, _document(tracker={"kind": "serial", "device": "/dev/parapose-no-such-port"}))
    assert main(["run", str(path), "--check"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tracker.device: /dev/parapose-no-such-port" in err[0]
    assert main(["run", str(_write(tmp_path, BASE)), "--check"]) == 0


FULL = tomllib.loads(
    Path(__file__).parents[1].joinpath("docs/run-file.md").read_text().split("```toml")[1].split("```")[0]
)


def _typos() -> list[Any]:
    cases = []
    for table, content in FULL.items():
        if not isinstance(content, dict):
            continue
        for key in content:
            for typo in {key[:-1], key + "s", key.replace("_", "", 1), key.upper()} - {key}:
                cases.append(pytest.param(table, key, typo, id=f"{table}.{typo}"))
    return cases


@pytest.mark.parametrize(("table", "key", "typo"), _typos())
def test_every_did_you_mean_names_a_key_that_exists(table: str, key: str, typo: str) -> None:
    document = {
        name: dict(content) if isinstance(content, dict) else content for name, content in FULL.items()
    }
    document["tracker"] = (
        {"kind": "udp", "bind": "127.0.0.1:0"} if table != "tracker" else document["tracker"]
    )
    document[table][typo] = document[table].pop(key)
    try:
        load_run_string(tomli_w.dumps(document))
    except ScenarioError as error:
        for suggested in re.findall(r"did you mean '([^']+)'", str(error)):
            assert suggested in FULL[table] or suggested in {
                "kind",
                "device",
                "baud",
                "angle_unit",
                "bind",
            }, str(error)
