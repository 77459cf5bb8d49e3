"""``cognav serve --certfile --keyfile``: HTTPS with a self-signed certificate made by the
``openssl`` command line here (skipped without it); plain HTTP to it gets nothing; a client
that does not trust the certificate is refused; bad TLS flags are one line (exit 2)."""

from __future__ import annotations

import http.client
import json
import shutil
import ssl
import subprocess
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from cognav.agents.specs import spec_from_mapping
from cognav.cli import main
from cognav.core.errors import CognavError
from cognav.serve.app import RobotServer, tls_context
from cognav.serve.client import ServerClient

TOKEN = "bridge-tls-token-0123456789"

pytestmark = [
    pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command"),
    pytest.mark.usefixtures("no_proxy"),
]


@pytest.fixture(scope="module")
def cert(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A self-signed certificate for 127.0.0.1 and its key (PEM)."""
    d = tmp_path_factory.mktemp("tls")
    crt, key = d / "cert.pem", d / "key.pem"
    subprocess.run(
        [
            "openssl",
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-days",
            "1",
            "-subj",
            "/CN=127.0.0.1",
            "-addext",
            "subjectAltName=IP:127.0.0.1",
            "-keyout",
            str(key),
            "-out",
            str(crt),
        ],  # fmt: skip
        check=True,
        capture_output=True,
    )
    return crt, key


@pytest.fixture
def server(cert: tuple[Path, Path]) -> Iterator[RobotServer]:
    ctx = tls_context(str(cert[0]), str(cert[1]))
    with RobotServer(spec_from_mapping({"agent": "random"}), TOKEN, "127.0.0.1", 0, tls=ctx) as s:
        yield s


def test_https_with_the_certificate_trusted(
    server: RobotServer, cert: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert server.url.startswith("https://127.0.0.1:")
    trusted = ssl.create_default_context(cafile=str(cert[0]))
    req = urllib.request.Request(server.url + "/health")
    req.add_header("Authorization", f"Bearer {TOKEN}")
    with urllib.request.urlopen(req, context=trusted, timeout=30) as resp:
        assert resp.status == 200 and json.loads(resp.read())["status"] == "ok"
    # without the token: still 401, over TLS
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(server.url + "/health", context=trusted, timeout=30)
    assert info.value.code == 401
    # cognav's own client trusts it through SSL_CERT_FILE, and only then
    with pytest.raises(CognavError, match="CERTIFICATE_VERIFY_FAILED|certificate verify"):
        ServerClient(server.url, TOKEN).health()
    monkeypatch.setenv("SSL_CERT_FILE", str(cert[0]))
    assert ServerClient(server.url, TOKEN).health()["agent"] == "random"


def test_plain_http_to_the_https_port_gets_no_answer(
    server: RobotServer, cert: tuple[Path, Path]
) -> None:
    host, port = server.address
    conn = http.client.HTTPConnection(host, port, timeout=30)
    with pytest.raises((http.client.HTTPException, OSError)):
        conn.request("GET", "/health", headers={"Authorization": f"Bearer {TOKEN}"})
        conn.getresponse()
    conn.close()
    # the server still serves TLS clients afterwards
    trusted = ssl.create_default_context(cafile=str(cert[0]))
    req = urllib.request.Request(server.url + "/health")
    req.add_header("Authorization", f"Bearer {TOKEN}")
    with urllib.request.urlopen(req, context=trusted, timeout=30) as resp:
        assert resp.status == 200


def test_bad_tls_flags_are_one_line(
    cert: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("COGNAV_TOKEN", TOKEN)
    base = ["serve", "--agent", "random", "--port", "0"]
    other = tmp_path / "other.pem"
    subprocess.run(
        ["openssl", "genrsa", "-out", str(other), "2048"], check=True, capture_output=True
    )
    cases = [
        (["--keyfile", str(cert[1])], "--keyfile needs --certfile"),
        (["--certfile", str(tmp_path / "none.pem"), "--keyfile", str(cert[1])], "no such file"),
        (["--certfile", str(cert[0]), "--keyfile", str(other)], "cannot load"),
        (["--certfile", str(cert[1])], "cannot load"),  # a key is no certificate
    ]
    for flags, expected in cases:
        assert main([*base, *flags]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and expected in err, (flags, err)
    with pytest.raises(CognavError, match="cannot load"):
        tls_context(str(cert[0]), str(other))
