"""The command table of ``parapose``: each command's module registers exactly the names the table
gives it, and a command line imports only its command's module."""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys

import pytest

main_module = importlib.import_module("parapose.cli.main")
COMMAND_MODULES: dict[str, str] = main_module.COMMAND_MODULES


def registered_names(module_name: str) -> list[str]:
    parser = argparse.ArgumentParser()
    commands = parser.add_subparsers()
    importlib.import_module(f"parapose.cli.{module_name}").register(commands)
    return list(commands.choices)


@pytest.mark.parametrize("module_name", sorted(set(COMMAND_MODULES.values())))
def test_each_module_registers_the_names_the_table_gives_it(module_name: str) -> None:
    expected = [name for name, module in COMMAND_MODULES.items() if module == module_name]
    assert registered_names(module_name) == expected


def test_every_command_module_is_in_the_table() -> None:
    from pathlib import Path

    folder = Path(main_module.__file__).parent
    # calibrate_emulate_cmd and emulate_robot_cmd register sub-actions under their parents.
    parents = {path.stem for path in folder.glob("*_cmd.py")} - {"calibrate_emulate_cmd", "emulate_robot_cmd"}
    assert parents == set(COMMAND_MODULES.values())


def test_a_named_command_parses_as_with_every_command_registered() -> None:
    argv = ["ik", "--pose", "0", "0", "118.5", "0", "0", "0"]
    lazy = vars(main_module.build_parser(argv).parse_args(argv))
    full = vars(main_module.build_parser().parse_args(argv))
    assert lazy == full


def test_an_unknown_command_is_refused_naming_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main_module.main(["nonsense"]) == 2
    error = capsys.readouterr().err
    assert all(name in error for name in COMMAND_MODULES)


def test_a_command_imports_only_its_module() -> None:
    """`parapose emulate --help` (what each emulator child starts with) imports no calibration."""
    probe = (
        "import sys; from parapose.cli import main; code = main(['emulate', '--help']); "
        "print(sorted(m for m in ('parapose.cli.calibrate_cmd', 'parapose.calibrate', "
        "'parapose.cli.demo_cmd', 'matplotlib') if m in sys.modules)); sys.exit(code)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout
