"""The live view from Python (``docs/live-view.md``): the run file's ``[view]`` keys, a taken port
refused before motion naming the key, ``parapose view RUN.mcap`` and ``parapose simulate --live``
watched by Foxglove's own WebSocket client under Node (``tests/view_client``, ``make view-client``),
and the shipped Foxglove layout against the topics and fields the server advertises."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from parapose import Robot
from parapose.errors import RunError, ScenarioError
from parapose.run.file import load_run_string
from parapose.run.view_keys import ViewSettings, start_view
from runfiles import thesis_run
from runlog_synth import moving_run, write_log

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "tests" / "view_client"
LAYOUT = ROOT / "docs" / "foxglove" / "parapose-layout.json"
needs_client = pytest.mark.skipif(
    not (CLIENT / "node_modules" / "@foxglove" / "ws-protocol").is_dir(),
    reason="the Foxglove client is not installed: run `make view-client`",
)
HEAD = '[tracker]\nkind = "none"\n'


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _client(port: int, *args: str, timeout_s: float = 60.0) -> dict[str, Any]:
    """Foxglove's client (``client.mjs``) against ``127.0.0.1:port``: its JSON summary."""
    done = subprocess.run(
        ["node", "client.mjs", "--url", f"ws://127.0.0.1:{port}", *args],
        cwd=CLIENT,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=True,
    )
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def _wait_listening(port: int, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise AssertionError(f"nothing listens on {port}")


def test_view_keys_are_read_and_checked() -> None:
    run = load_run_string(thesis_run(0.5, sections=HEAD))
    assert run.view is None
    text = HEAD + '[view]\nenabled = true\naddress = "127.0.0.1:0"\nscene_rate_hz = 60\n'
    run = load_run_string(thesis_run(0.5, sections=text))
    assert run.view == ViewSettings(host="127.0.0.1", port=0, scene_rate_hz=60.0, client_backlog=1024)
    bad = {
        'address = "localhost"': ("view.address", "bad_address"),
        'address = "127.0.0.1:70000"': ("view.address", "bad_address"),
        "scene_rate_hz = 61": ("view.scene_rate_hz", "out_of_range"),
        "scene_rate_hz = 0": ("view.scene_rate_hz", "out_of_range"),
        "client_backlog = 0": ("view.client_backlog", "out_of_range"),
        "port = 8765": ("view.port", "unknown_key"),
    }
    for line, (field, code) in bad.items():
        with pytest.raises(ScenarioError) as caught:
            load_run_string(thesis_run(0.5, sections=f"{HEAD}[view]\nenabled = true\n{line}\n"))
        assert (caught.value.field, caught.value.code) == (field, code), (line, caught.value)


def test_a_taken_port_is_refused_before_motion_naming_the_key() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(RunError) as caught:
            start_view(Robot.preset("thesis"), ViewSettings(host="127.0.0.1", port=port))
    assert caught.value.code == "view_port_in_use"
    assert "view.address" in str(caught.value) and f"127.0.0.1:{port}" in str(caught.value)


@needs_client
def test_parapose_view_serves_a_log_that_foxgloves_client_decodes(tmp_path: Path) -> None:
    log = tmp_path / "run.mcap"
    write_log(log, moving_run(n=3000))
    port = _free_port()
    command = [sys.executable, "-m", "parapose", "view", str(log), "--address", f"127.0.0.1:{port}", "--json"]
    server = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_listening(port)
        seen = _client(
            port, "--topics", "/scene,/tf,/plot/pose_error", "--seconds", "2.5", "--min-count", "5"
        )
        out, err = server.communicate(timeout=60)
    finally:
        server.kill()
    assert server.returncode == 0, err
    assert json.loads(out)["ticks"] == 3000
    topics = seen["topics"]
    ids = [entity["id"] for entity in topics["/scene"]["last"]["entities"]]
    assert ids == ["base", "legs", "platform", "setpoint"]
    assert topics["/scene"]["schema"] == "foxglove.SceneUpdate"
    assert [t["child_frame_id"] for t in topics["/tf"]["last"]["transforms"]] == ["platform", "setpoint"]
    assert "x_mm" in topics["/plot/pose_error"]["last"]


@needs_client
def test_simulate_live_shows_the_twin() -> None:
    port = _free_port()
    command = [sys.executable, "-m", "parapose", "simulate", "thesis-nonlinear", "--duration", "3"]
    server = subprocess.Popen(
        [*command, "--live", f"127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_listening(port, timeout_s=120)
        seen = _client(port, "--topics", "/scene,/plot/tracker", "--seconds", "2.5", "--min-count", "5")
        _, err = server.communicate(timeout=60)
    finally:
        server.kill()
    assert server.returncode == 0, err
    scene = seen["topics"]["/scene"]["last"]
    assert [entity["id"] for entity in scene["entities"]] == [
        "base",
        "legs",
        "platform",
        "tracker_ghost",
        "setpoint",
    ]
    assert seen["topics"]["/plot/tracker"]["last"]["rate_hz"] > 0


def _layout_paths(layout: dict[str, Any]) -> list[str]:
    paths = []
    for panel, config in layout["configById"].items():
        if panel.startswith("Plot!"):
            paths += [path["value"] for path in config["paths"]]
        elif panel.startswith("RawMessages!"):
            paths.append(config["topicPath"])
        elif panel.startswith("3D!"):
            paths += list(config["topics"])
    return paths


@needs_client
def test_the_layout_names_only_advertised_topics_and_fields() -> None:
    server = start_view(Robot.preset("thesis"), ViewSettings(host="127.0.0.1", port=0))
    try:
        seen = _client(server.port, "--mode", "nothing", "--seconds", "0.5")
    finally:
        server.close()
    schemas = seen["schemas"]
    layout = json.loads(LAYOUT.read_text())
    paths = _layout_paths(layout)
    assert any(path.startswith("/plot/joints.") for path in paths)
    for path in paths:
        topic, _, field = path.partition(".")
        assert topic in schemas, path
        if field:
            assert field.split("[")[0] in schemas[topic]["properties"], path
    assert schemas["/scene"] == "foxglove.SceneUpdate" and schemas["/tf"] == "foxglove.FrameTransforms"


def test_a_replay_needs_matching_rows() -> None:
    import numpy as np

    server = start_view(Robot.preset("thesis"), ViewSettings(host="127.0.0.1", port=0))
    try:
        six = np.zeros((3, 6))
        with pytest.raises(Exception, match="3 rows"):
            server.replay([0.0, 0.001, 0.002], [1, 2], six, six, six, six)
        server.replay([0.0, 0.001, 0.002], [1, 2, 3], six, six, six, six, speed=10.0)
    finally:
        stats = server.close()
    assert stats["ticks"] == 3 and stats["dropped"] == 0


class _Echo:
    """A Python actuator driver whose joints follow their setpoints exactly (docs/actuator-driver.md)."""

    def __init__(self, angles_rad: Any) -> None:
        self.angles_rad = [float(a) for a in angles_rad]

    def read_state(self, timeout_s: float) -> tuple[list[float], None, int]:
        return self.angles_rad, None, 0

    def exchange(
        self, sequence: int, mode: str, values: list[float], timeout_s: float
    ) -> tuple[list[float], None, int]:
        self.angles_rad = list(values)
        return self.angles_rad, None, 0


def _log_scenes(path: Path) -> list[Any]:
    """The ``/scene`` messages of a log, decoded by the ``mcap`` reader from the file's own protobuf
    schema (``mcap-protobuf-support``), with the ``/tf`` count."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [
            (channel.topic, schema.name, message)
            for schema, channel, _, message in reader.iter_decoded_messages(topics=["/scene", "/tf"])
        ]


@needs_client
def test_a_run_with_view_is_watched_live_and_logs_the_scene(tmp_path: Path) -> None:
    from parapose.run import run_experiment

    port = _free_port()
    loop = "[loop]\nrealtime = false\nrate_hz = 200\nexchange_timeout_ms = 4\n"
    sections = f'{HEAD}{loop}[view]\nenabled = true\naddress = "127.0.0.1:{port}"\n'
    run = load_run_string(thesis_run(4.0, sections=sections))
    robot = Robot.preset("thesis")
    driver = _Echo(robot.ik(robot.home))
    results: list[Any] = []
    runner = threading.Thread(
        target=lambda: results.append(run_experiment(run, tmp_path, actuators=driver, figures=False))
    )
    runner.start()
    try:
        _wait_listening(port)
        seen = _client(
            port,
            "--topics",
            "/scene,/tf,/plot/joints/full,/plot/status",
            "--seconds",
            "3",
            "--min-count",
            "10",
        )
    finally:
        runner.join(timeout=120)
    assert results and results[0].finished, results and results[0].report["stop"]
    topics = seen["topics"]
    assert [e["id"] for e in topics["/scene"]["last"]["entities"]] == ["base", "legs", "platform", "setpoint"]
    assert topics["/plot/joints/full"]["count"] > topics["/scene"]["count"]
    assert len(topics["/plot/joints/full"]["last"]["angles_deg"]) == 6
    # The same scene in the log, decoded from the file's own schemas; the reader still reads it.
    from parapose.run.log import read_run_log

    log = read_run_log(tmp_path / "run.mcap")
    assert log.complete and log.problems == ()
    logged = _log_scenes(tmp_path / "run.mcap")
    scenes = [message for topic, _, message in logged if topic == "/scene"]
    assert {name for _, name, _ in logged} == {"foxglove.SceneUpdate", "foxglove.FrameTransforms"}
    assert len(logged) == 2 * len(scenes)
    expected = (log.log_time_ns[-1] - log.log_time_ns[0]) * 1e-9 * 30  # 30 Hz over the log
    assert abs(len(scenes) - expected) <= 0.1 * expected + 2, (len(scenes), expected)  # whole ticks apart
    assert [e.id for e in scenes[-1].entities] == ["base", "legs", "platform", "setpoint"]
    assert len(scenes[-1].entities[1].cylinders) == 18
