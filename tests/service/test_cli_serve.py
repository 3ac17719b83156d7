"""``mlncla serve``: the command starts the service, on loopback by default."""

from __future__ import annotations

import contextlib
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from mlncla.cli import main
from mlncla.service import server as server_module


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_serve_listens_on_loopback_and_stops_cleanly(kb_file: Path, stop: signal.Signals) -> None:
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mlncla",
            "serve",
            str(kb_file),
            "--port",
            "0",
            "--log-level=warning",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stderr is not None
        line = process.stderr.readline()
        assert line.startswith(f"serving {kb_file} on http://127.0.0.1:"), line
        url = line.split(" on ", 1)[1].split(" ", 1)[0]
        assert url + "/docs" in line
        health = httpx.get(url + "/health", timeout=30).json()
        assert health["step"] == 0
        process.send_signal(stop)
        assert process.wait(timeout=30) == 0
        assert process.stderr.read().endswith(f"stopped serving {kb_file}\n")
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        if process.stderr is not None:
            process.stderr.close()


def _descendants(pid: int) -> set[int]:
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier}
        found |= frontier
    return found


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.timing  # a stop within 4 s: on an otherwise idle machine
def test_sigterm_stops_a_server_computing_a_heavy_query(kb_file: Path) -> None:
    command = [sys.executable, "-m", "mlncla", "serve", str(kb_file), "--port", "0"]
    command += ["--log-level=critical", "--workers", "1", "--shutdown-timeout", "1"]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stderr is not None
        url = process.stderr.readline().split(" on ", 1)[1].split(" ", 1)[0]
        assert httpx.get(url + "/health", timeout=60).status_code == 200  # workers started
        workers = _descendants(process.pid)
        assert workers, "no worker processes"
        heavy = {"evidence": [f"HasSize(Crate{i}, D2)" for i in range(60)], "timeout": 60}
        asked = threading.Thread(target=_ask, args=(url, heavy), daemon=True)
        asked.start()
        time.sleep(0.5)  # computing
        started = time.monotonic()
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=30) == 0
        assert time.monotonic() - started < 4
        deadline = time.monotonic() + 2
        while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [pid for pid in workers if _running(pid)]
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        if process.stderr is not None:
            process.stderr.close()


def _ask(url: str, body: dict[str, object]) -> None:
    with contextlib.suppress(httpx.HTTPError):
        httpx.post(url + "/query", json=body, timeout=60)


def test_serve_errors_are_cli_errors(
    tmp_path: Path, kb_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["serve", str(tmp_path / "missing.kb")]) == 1
    err = capsys.readouterr().err
    assert "error: no knowledge base at" in err and "mlncla kb init" in err


def test_serve_without_the_service_extra_says_how_to_install_it(
    kb_file: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in [
        m for m in sys.modules if m == "mlncla.service" or m.startswith("mlncla.service.")
    ]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "fastapi", None)
    assert main(["serve", str(kb_file)]) == 1
    err = capsys.readouterr().err
    assert "'mlncla serve' needs fastapi, which is not installed" in err
    assert "pip install 'mlncla[serve]'" in err


def test_the_listening_socket_is_tcp_so_responses_are_not_delayed() -> None:
    # asyncio sets TCP_NODELAY on accepted connections only if the listening socket says
    # it is IPPROTO_TCP; without it each response waited ~40 ms for a delayed ACK.
    sock = server_module._listen("127.0.0.1", 0)
    try:
        assert sock.proto == socket.IPPROTO_TCP
    finally:
        sock.close()
