"""``coopid replay`` (``python -m coopid replay``) and the replay script."""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import urllib.request

import pytest

pytest.importorskip("meshcat")
pytest.register_assert_rewrite("replay_support")

from replay_support import ROOT  # noqa: E402

pytest_plugins = ["replay_support"]


def test_cli_serves_for_a_duration(runs):
    proc = subprocess.Popen([sys.executable, "-m", "coopid", "replay", *map(str, runs), "--port", "0",
                             "--no-open", "--duration", "3"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        match = re.search(r"serving on (http://127\.0\.0\.1:(\d+)/static/)", line)
        assert match, line + proc.stderr.read()
        assert urllib.request.urlopen(match.group(1), timeout=10).status == 200
        out = line + proc.stdout.read()      # to the end: the server stops after 3 s
        proc.wait(timeout=30)
        err = proc.stderr.read()
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "hand-fixed" in out and "hand-floating" in out and "server stopped" in out
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", int(match.group(2))), timeout=3):
        pass


def test_script_writes_side_by_side_html(tmp_path):
    html = tmp_path / "demo.html"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "replay_meshcat.py"), "--t-final", "0.3",
                           "--runs", str(tmp_path / "runs"), "--html", str(html)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert html.is_file() and "hand-floating" in proc.stdout
    assert (tmp_path / "runs" / "hand-fixed" / "run.json").is_file()
