"""demo.summary: presses, contact error, penetration and oscillation on hand-made traces."""

from __future__ import annotations

import numpy as np
import pytest

from demo.summary import find_presses, read_cycle_log, summarize_presses


def _reports(beta: np.ndarray, every: int) -> np.ndarray:
    rb = np.full(len(beta), -1)
    rb[::every] = np.clip(np.floor(beta[::every] + 0.5), 0, 180).astype(int)
    return rb


def test_wall_stop_press() -> None:
    # approach to 59.6, rest there, withdraw
    beta = np.concatenate(
        [np.linspace(30, 59.6, 300), np.full(500, 59.6), np.linspace(59.6, 30, 300)]
    )
    ps = find_presses(beta, _reports(beta, 10), 60.0)
    assert len(ps) == 1
    s = summarize_presses(ps, beta, 60.0)
    assert s["contact_error_deg"] == pytest.approx(-0.4)
    assert s["max_penetration_deg"] == 0.0
    assert s["oscillation_deg"] == 0.0  # resting: the withdrawal is not counted


def test_bouncing_press() -> None:
    t = np.arange(1000) / 1000
    approach = np.linspace(40, 63, 200)
    bounce = 62 + 3 * np.sin(2 * np.pi * 8 * t[:600])
    leave = np.linspace(62, 40, 200)
    beta = np.concatenate([approach, bounce, leave])
    ps = find_presses(beta, _reports(beta, 34), 60.0)
    s = summarize_presses(ps, beta, 60.0)
    assert s["presses"] == 1
    assert s["max_penetration_deg"] == pytest.approx(5.0, abs=0.05)
    assert s["contact_error_deg"] == pytest.approx(63.0 - 60.0, abs=0.2)  # first stop
    assert s["oscillation_deg"] >= 4.0


def test_two_presses_and_none() -> None:
    one = np.concatenate([np.linspace(20, 61, 100), np.full(100, 61), np.linspace(61, 20, 100)])
    beta = np.concatenate([one, one])
    assert summarize_presses(find_presses(beta, _reports(beta, 5), 60), beta, 60)["presses"] == 2
    none = np.linspace(0, 30, 50)
    s = summarize_presses(find_presses(none, _reports(none, 5), 60), none, 60)
    assert s["presses"] == 0 and np.isnan(s["contact_error_deg"])


def test_read_cycle_log_skips_a_torn_last_row(tmp_path) -> None:
    p = tmp_path / "log.csv"
    p.write_text(
        "t_s,beta_deg,report_byte,mode,motor_on,watchdog\n"
        "0.000,10.0,10,free,1,0\n0.001,10.5,,free,1,0\n0.002,1"
    )
    tr = read_cycle_log(p)
    assert len(tr) == 2  # the torn row is not data
    assert list(tr.report_byte[:2]) == [10, -1]
