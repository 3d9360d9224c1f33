"""``parapose tracker probe``'s protocol-independent parts: URLs, refusals, the general diagnoses,
the report. Each motion-capture driver's own tests probe its emulator end to end."""

from __future__ import annotations

import math

import pytest

from parapose.cli.main import main
from parapose.errors import InvalidInputError, RunError
from parapose.run.probe import BodyProbe, TrackerProbe, parse_tracker_url, probe_tracker


def _body(id_: int, name: str | None, seen: int, tracked: int) -> BodyProbe:
    return BodyProbe(id_, name, seen, tracked, 100.0 if tracked > 1 else math.nan, math.nan, None, None)


@pytest.mark.parametrize("url", ["localhost:1510", "natnet:", "ftp://host", "//host"])
def test_a_url_without_a_known_scheme_is_refused_with_the_forms(url: str) -> None:
    with pytest.raises(InvalidInputError) as caught:
        parse_tracker_url(url)
    assert caught.value.code == "bad_url"
    assert url in str(caught.value)


def test_a_tracker_without_rigid_bodies_cannot_be_probed() -> None:
    with pytest.raises(RunError) as caught:
        probe_tracker({"kind": "udp", "bind": "127.0.0.1:0"}, 0.2)
    assert caught.value.code == "invalid_argument"
    assert "no rigid bodies to probe" in str(caught.value)


@pytest.mark.parametrize("duration_s", [0.0, 0.05, 601.0, math.nan])
def test_the_duration_is_bounded(duration_s: float) -> None:
    with pytest.raises(InvalidInputError, match=r"0\.1 to 600 s"):
        probe_tracker({"kind": "udp", "bind": "127.0.0.1:0"}, duration_s)


def test_the_general_diagnoses_say_what_to_fix() -> None:
    from parapose.run import probe as probe_module

    silent = TrackerProbe("natnet", "4.1", 2.0, 0, 0, 0, ())
    assert "no frame arrived in 2 s" in probe_module._general_diagnoses(silent)[0]
    bodies = (_body(1, "Platform", 10, 10), _body(2, "Tool", 0, 0), _body(3, None, 10, 0))
    report = TrackerProbe("natnet", "4.1", 2.0, 10, 1, 0, bodies)
    found = probe_module._general_diagnoses(report)
    assert any("1 packets could not be decoded" in d for d in found)
    assert any("'Tool' (2) is described but not streamed" in d for d in found)
    assert any("id 3 is streamed but never tracked" in d for d in found)
    assert not TrackerProbe("natnet", "4.1", 2.0, 10, 0, 0, bodies[:1], ()).diagnoses
    assert TrackerProbe("natnet", "4.1", 2.0, 10, 0, 0, bodies[:1]).usable
    assert not TrackerProbe("natnet", "4.1", 2.0, 10, 0, 0, bodies[2:]).usable
    document = TrackerProbe(**{**report.__dict__, "diagnoses": tuple(found)}).to_dict()
    assert document["bodies"][1]["name"] == "Tool" and document["usable"] is False


def test_the_cli_explains_the_urls_and_refuses_a_bad_one(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tracker", "probe", "--help"]) == 0
    out = capsys.readouterr().out
    assert "natnet://HOST[:PORT]" in out and "vrpn://NAME@HOST[:PORT]" in out and "qtm://HOST[:PORT]" in out
    assert main(["tracker", "probe", "ftp://x"]) != 0
    err = capsys.readouterr().err
    assert "not a motion-capture protocol" in err
