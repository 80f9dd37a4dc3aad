"""Fixtures of the report tests: Debian's headless Chromium renders a report as a reader sees it."""

import fcntl
import os
import subprocess
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]


@pytest.fixture(scope="session")
def chromium():
    """Debian's headless chromium, installed with apt-get when it is missing (never skipped)."""
    if not CHROMIUM.exists():
        # Serialise installs between pytest-xdist workers (apt holds a lock of its own too).
        with open("/tmp/sporadic-chromium-install.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not CHROMIUM.exists():
                cmd = "apt-get update && apt-get -o DPkg::Lock::Timeout=600 install -y chromium"
                env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
                try:
                    proc = subprocess.run(
                        cmd, shell=True, capture_output=True, text=True, timeout=1500, env=env
                    )
                    tail = (proc.stdout + proc.stderr).strip().splitlines()[-5:]
                    ok = proc.returncode == 0
                except subprocess.TimeoutExpired:
                    ok, tail = False, ["timed out after 1500 s"]
                if not ok or not CHROMIUM.exists():
                    pytest.fail(
                        f"the HTML report test needs {CHROMIUM}; installing it with "
                        f"'{cmd}' failed (needs root and network to the Debian mirror): "
                        + " | ".join(tail)
                    )
    return CHROMIUM


def run_chromium(binary, tmp_path, *args):
    profile = tmp_path / "chromium-profile"
    profile.mkdir(exist_ok=True)
    proc = subprocess.run(
        [str(binary), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


@pytest.fixture
def browse(chromium, tmp_path):
    """``browse(*args)``: run headless Chromium with a fresh profile; returns its stdout."""
    return lambda *args: run_chromium(chromium, tmp_path, *args)
