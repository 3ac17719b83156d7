"""Who may talk to the service: the bearer token, the Host allow-list, CORS and TLS."""

from __future__ import annotations

import shutil
import ssl
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from mlncla.cli import main
from mlncla.service import ServerThread, ServiceOptions, ServiceStartError
from mlncla.service.middleware import host_name
from mlncla.service.server import TLS, check_exposure
from tests.service.conftest import Service, _serve
from tests.service.test_http import _files

TOKEN = "k3Yq-0dF8s_T2aR9vLmW4nPx"
serving = contextmanager(_serve)


@pytest.fixture
def guarded(kb_file: Path) -> Iterator[Service]:
    yield from _serve(kb_file, ServiceOptions(workers=1, token=TOKEN, allowed_hosts=("robot.lan",)))


def test_without_the_token_nothing_is_answered_and_nothing_changes(guarded: Service) -> None:
    client = guarded.client
    before = _files(guarded.kb)
    cases = {
        "missing": {},
        "wrong": {"Authorization": "Bearer " + TOKEN[:-1] + "y"},
        "another scheme": {"Authorization": "Basic " + TOKEN},
    }
    for case, headers in cases.items():
        for method, path, body in [
            ("POST", "/undo", {"to": 0}),
            ("POST", "/steps", {"evidence": ["IsA(Cup, Container)"]}),
            ("GET", "/health", None),
            ("GET", "/export", None),
        ]:
            response = client.request(method, path, json=body, headers=headers)
            assert response.status_code == 401, (case, path)
            assert response.headers["www-authenticate"].startswith("Bearer"), case
            assert response.json()["error"] == "AuthenticationError"
            assert "--token-file" in response.json()["hint"]
    missing = client.post("/undo", json={"to": 0}).json()
    assert missing["message"] == (
        "this service needs a bearer token: send 'Authorization: Bearer <token>'"
    )
    wrong = client.post("/undo", json={"to": 0}, headers=cases["wrong"])
    assert (
        wrong.json()["message"] == "the bearer token is not the one this service was started with"
    )
    assert wrong.headers["www-authenticate"] == 'Bearer error="invalid_token"'
    assert _files(guarded.kb) == before
    authorised = {"Authorization": "Bearer " + TOKEN}
    assert client.get("/health", headers=authorised).json()["step"] == 0
    assert client.post("/undo", json={"to": 0}, headers=authorised).status_code == 201


def test_a_foreign_host_is_refused_and_changes_nothing(guarded: Service) -> None:
    client = guarded.client
    authorised = {"Authorization": "Bearer " + TOKEN}
    before = _files(guarded.kb)
    for host in ["attacker.example", "attacker.example:8000", "127.0.0.2", "localhost.evil"]:
        response = client.post("/undo", json={"to": 0}, headers={**authorised, "Host": host})
        assert response.status_code == 400, host
        body = response.json()
        assert body["error"] == "HostNotAllowedError"
        assert body["message"] == f"this service does not answer to Host {host!r}"
        assert "DNS rebinding" in body["hint"] and "--allowed-host" in body["hint"]
    assert _files(guarded.kb) == before
    for host in ["localhost", "LOCALHOST:1234", "127.0.0.1:9", "[::1]:8000", "robot.lan:8000"]:
        response = client.get("/health", headers={**authorised, "Host": host})
        assert response.status_code == 200, host


def test_host_names() -> None:
    assert host_name("Robot.LAN.:80") == "robot.lan"
    assert host_name("[::1]") == "[::1]" and host_name("::1") == "[::1]"
    assert host_name("localhost:http") == "localhost:http"  # no port: matches nothing


def test_no_cors_unless_configured(service: Service, kb_file: Path) -> None:
    preflight = {
        "Origin": "https://ui.example",
        "Access-Control-Request-Method": "POST",
        "Access-Control-Request-Headers": "authorization, content-type",
    }
    response = service.client.options("/query", headers=preflight)
    assert "access-control-allow-origin" not in response.headers
    simple = service.client.get("/health", headers={"Origin": "https://ui.example"})
    assert "access-control-allow-origin" not in simple.headers
    options = ServiceOptions(workers=1, cors_origins=("https://ui.example",))
    with serving(kb_file, options) as cors:
        allowed = cors.client.options("/query", headers=preflight)
        assert allowed.status_code == 200
        assert allowed.headers["access-control-allow-origin"] == "https://ui.example"
        other = cors.client.options("/query", headers={**preflight, "Origin": "https://x.example"})
        assert "access-control-allow-origin" not in other.headers
        simple = cors.client.get("/health", headers={"Origin": "https://ui.example"})
        assert simple.headers["access-control-allow-origin"] == "https://ui.example"


def test_non_loopback_needs_a_token(kb_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ServiceStartError, match=r"refusing to serve on 0\.0\.0\.0 without a token"):
        check_exposure("0.0.0.0", ServiceOptions())
    exposed = check_exposure("192.0.2.7", ServiceOptions(token=TOKEN))
    assert exposed.allowed_hosts == ("192.0.2.7",)  # its own address is a good Host
    assert check_exposure("0.0.0.0", ServiceOptions(token=TOKEN)).allowed_hosts == ()
    assert main(["serve", str(kb_file), "--host", "0.0.0.0", "--port", "0"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: refusing to serve on 0.0.0.0 without a token")
    assert "--token-file" in err and "MLNCLA_TOKEN" in err


def test_token_files_and_variables(
    kb_file: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    missing = tmp_path / "missing.token"
    assert main(["serve", str(kb_file), "--token-file", str(missing)]) == 1
    err = capsys.readouterr().err
    assert f"error: cannot read the token file {missing}: No such file or directory" in err
    short = tmp_path / "short.token"
    short.write_text("hunter2\n")
    assert main(["serve", str(kb_file), "--token-file", str(short)]) == 1
    err = capsys.readouterr().err
    assert "ServiceOptions.token must be None or at least 16 printable ASCII characters" in err
    assert "hunter2" not in err and "secrets.token_urlsafe" in err
    monkeypatch.setenv("MLNCLA_TOKEN", "hunter2")
    assert main(["serve", str(kb_file)]) == 1
    assert "hunter2" not in capsys.readouterr().err
    with pytest.raises(Exception, match=r"ServiceOptions\.token must be") as raised:
        ServiceOptions(token="with a space in it, long enough")
    assert "with a space" not in str(raised.value)


def _certificate(folder: Path) -> tuple[Path, Path]:
    if shutil.which("openssl") is None:
        pytest.skip("the openssl command is not installed")
    cert, key = folder / "cert.pem", folder / "key.pem"
    done = subprocess.run(
        [
            *("openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1"),
            *("-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"),
            *("-keyout", str(key), "-out", str(cert)),
        ],
        capture_output=True,
        check=False,
    )
    if done.returncode != 0:
        pytest.skip(f"openssl cannot make a certificate: {done.stderr.decode()[:200]}")
    return cert, key


def test_tls(kb_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cert, key = _certificate(tmp_path)
    options = ServiceOptions(workers=1)
    with ServerThread(kb_file, options=options, tls=TLS(cert, key)) as server:
        assert server.url.startswith("https://127.0.0.1:")
        trusted = ssl.create_default_context(cafile=str(cert))
        with httpx.Client(base_url=server.url, verify=trusted, timeout=30) as client:
            assert client.get("/health").json()["step"] == 0
        with (
            httpx.Client(base_url=server.url, timeout=30) as untrusting,
            pytest.raises(httpx.ConnectError),
        ):
            untrusting.get("/health")
    with pytest.raises(ServiceStartError, match=r"cannot use .* for TLS"):
        TLS(key, cert).check()
    assert main(["serve", str(kb_file), "--ssl-certfile", str(tmp_path / "none.pem")]) == 1
    assert "for TLS: No such file or directory" in capsys.readouterr().err
    assert main(["serve", str(kb_file), "--ssl-keyfile", str(key)]) == 1
    assert "error: --ssl-keyfile needs --ssl-certfile" in capsys.readouterr().err
