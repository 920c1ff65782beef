"""Shared fixtures: one small wet drum run per session, in pytest's own temporary
directory (tmp_path_factory). pytest.ini here sets tmp_path_retention_policy = failed:
the directory is removed when every test passed and kept when one failed (its path is
then printed at the end of the run)."""
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DRUM = ROOT / "target" / "release" / "drum"
MADE = []   # the directories the fixtures made, for the end-of-run note


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory):
    """runs/quick.toml cut to 400 particles and 2 rotations (wetted at 0.5), with a
    checkpoint every rotation: made once, shared by every test module."""
    tmp = tmp_path_factory.mktemp("drum-run")
    with open(ROOT / "runs" / "quick.toml", "rb") as f:
        config = tomllib.load(f)
    assert config["particles"]["count"] == 1000
    text = (ROOT / "runs" / "quick.toml").read_text()
    text = text.replace("count = 1000", "count = 400").replace("rotations = 3.0", "rotations = 2.0")
    text = text.replace("after_rotations = 1.0", "after_rotations = 0.5")
    text = text.replace("seed_granule = 100", "seed_granule = 30").replace("free_wet = 200", "free_wet = 60")
    small = tomllib.loads(text)
    assert small["particles"]["count"] == 400 and small["run"]["rotations"] == 2.0, "runs/quick.toml changed"
    cfg = tmp / "small.toml"
    cfg.write_text(text)
    out = tmp / "run"
    MADE.append(out)
    done = subprocess.run([str(DRUM), "run", str(cfg), "--out", str(out), "--checkpoint-every", "1rot"],
                          capture_output=True, text=True)
    assert done.returncode == 0, f"drum run failed ({done.returncode}):\n{done.stderr}"
    return out


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if exitstatus != 0:
        for d in MADE:
            terminalreporter.write_line(f"kept for inspection (a test failed): {d}")
