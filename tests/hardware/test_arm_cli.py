"""``cooplift arm`` and software in the loop (``follow``)."""

from __future__ import annotations

import csv
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from cooplift.hardware.cli import arm_app
from cooplift.hardware.follow import RunFormatError, follow, load_run, resample

from arm_helpers import make_run

runner = CliRunner()


def run(*args: str):
    return runner.invoke(arm_app, list(args), catch_exceptions=False)


def test_single_commands_against_the_reference():
    assert "protocol 1.0" in run("version", "-p", "armref://").output
    r = run("joint", "1", "-45", "-p", "armref://")  # a negative angle is no option
    assert r.exit_code == 0 and "OK J 1 -450" in r.output
    r = run("pose", "100", "-20", "-p", "armref://")
    assert r.exit_code == 0 and "CL P 900 -200" in r.output and "clamped" in r.output
    for args, reply in ((("gripper", "30"), "OK G 30"), (("speed", "3", "90"), "OK S 3 90"),
                        (("watchdog", "0"), "OK W 0"), (("stop",), "OK X")):
        r = run(*args, "-p", "armref://")
        assert r.exit_code == 0 and reply in r.output, r.output
    r = run("send", "J 2 5000", "-p", "armref://")
    assert r.exit_code == 0 and "CL J 2 900" in r.output
    r = run("state", "-p", "armref://")
    assert r.exit_code == 0 and "joint 1" in r.output and "idle" in r.output


def test_wait_polls_until_the_move_ends():
    t0 = time.monotonic()
    r = run("pose", "60", "-30", "--wait", "-p", "armref://")
    assert r.exit_code == 0 and "OK P 600 -300" in r.output
    assert time.monotonic() - t0 >= 60 / 180  # 60 deg at the default 180 deg/s


def test_errors_exit_nonzero_with_a_message():
    r = run("joint", "3", "10", "-p", "armref://")
    assert r.exit_code == 2 and "joint must be 1 or 2" in r.output
    r = run("send", "Z 1", "-p", "armref://")
    assert r.exit_code == 2 and "unknown command" in r.output
    r = run("version", "-p", "/dev/does-not-exist-cooplift")
    assert r.exit_code == 1 and "cannot open" in r.output


def test_port_from_the_environment(monkeypatch):
    monkeypatch.setenv("COOPLIFT_ARM_PORT", "armref://")
    assert "protocol 1.0" in run("version").output


def test_stream_prints_csv():
    r = run("stream", "-p", "armref://", "--rate", "20", "--duration", "0.2")
    lines = r.output.strip().splitlines()
    assert lines[0] == "t_s,q1_deg,q2_deg,gripper_pct,flags"
    assert 4 <= len(lines) - 1 <= 6
    assert lines[1].split(",")[1:] == ["0.0", "0.0", "0", "0"]


def test_run_directory_is_validated(tmp_path):
    with pytest.raises(RunFormatError, match="does not exist"):
        load_run(tmp_path)
    np.savez(tmp_path / "trajectory.npz", t=np.arange(3.0), joint_angles=np.zeros((3, 1, 3)))
    with pytest.raises(RunFormatError, match="shape"):
        load_run(tmp_path)
    np.savez(tmp_path / "trajectory.npz", t=np.array([0.0, 1.0, 1.0]),
             joint_angles=np.zeros((3, 1, 2)))
    with pytest.raises(RunFormatError, match="increasing"):
        load_run(tmp_path)
    np.savez(tmp_path / "trajectory.npz", t=np.arange(3.0), q=np.zeros((3, 1, 2)))
    with pytest.raises(RunFormatError, match="lacks"):
        load_run(tmp_path)
    r = run("follow", str(tmp_path), "-p", "armref://")
    assert r.exit_code == 2 and "lacks" in r.output
    make_run(tmp_path, n_agents=2)
    r = run("follow", str(tmp_path), "-p", "armref://", "--agent", "2")
    assert r.exit_code == 2 and "agent must be in 0..1" in r.output


def test_resample_is_linear_at_the_rate():
    t = np.array([0.0, 1.0])
    q = np.radians(np.array([[[0.0, 10.0]], [[90.0, -10.0]]]))
    tk, deg = resample(t, q, 0, 4.0)
    assert tk == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])
    assert deg[:, 0] == pytest.approx([0, 22.5, 45, 67.5, 90])
    assert deg[:, 1] == pytest.approx([10, 5, 0, -5, -10])


def _check_follow_outputs(res, samples: int) -> list[dict]:
    assert res.samples == samples
    rows = list(csv.DictReader(open(res.csv_path)))
    assert len(rows) == samples
    assert res.figure_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return rows


def test_follow_on_the_reference(tmp_path):
    run_dir = make_run(tmp_path / "run", duration=1.0, amplitude_deg=20)
    res = follow(run_dir, "armref://", agent=1, rate=25)
    rows = _check_follow_outputs(res, 26)
    assert res.csv_path == run_dir / "arm_follow_agent1.csv"
    assert max(res.rms_error_deg) < 3.0  # slow motion: the rate limiter keeps up
    assert res.clamped_samples == 0
    assert float(rows[0]["cmd_q1_deg"]) == pytest.approx(np.degrees(np.radians(20) * np.sin(1)),
                                                          abs=0.01)


def test_follow_on_the_emulated_firmware_clamps_and_rate_limits(tmp_path, emulator):
    """Software in the loop with the real firmware: joint 1 is commanded to 120 deg."""
    run_dir = make_run(tmp_path / "run", duration=1.5, beyond_limits=True)
    r = run("follow", str(run_dir), "-p", emulator.port, "--rate", "40", "--speed", "150",
            "--out", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(open(tmp_path / "out" / "arm_follow_agent0.csv")))
    assert len(rows) == 61
    target = np.array([float(x["target_q1_deg"]) for x in rows])
    reported = np.array([float(x["reported_q1_deg"]) for x in rows])
    cmd = np.array([float(x["cmd_q1_deg"]) for x in rows])
    clamped = np.array([int(x["clamped"]) for x in rows], dtype=bool)
    assert np.all(target <= 90.0) and target.max() == 90.0
    assert np.array_equal(clamped, np.round(cmd, 1) > 90.0)
    assert np.all(np.abs(reported) <= 90.0)
    # 150 deg/s limit: between samples 25 ms apart the arm moves at most ~3.75 deg
    # (plus the timing jitter of one 20 ms frame).
    assert np.max(np.abs(np.diff(reported))) <= 150 * 0.025 + 3.0 + 0.2
    assert "61 samples" in r.output
