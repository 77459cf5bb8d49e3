"""URL redaction: credentials and key-like query values never survive."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from cognav.core.redact import REDACTED, redact, redact_text, redact_url, url_has_credentials


def test_userinfo_and_secret_query_values_are_hidden() -> None:
    out = redact_url("http://me:pw@host:8000/v1?api_key=abc&x=1")
    assert out == "http://***@host:8000/v1?api_key=***&x=1"
    assert "pw" not in out and "abc" not in out


def test_plain_urls_are_unchanged() -> None:
    assert redact_url("http://127.0.0.1:8000/v1") == "http://127.0.0.1:8000/v1"


def test_text_and_nested_values() -> None:
    msg = "llm: cannot reach https://u:s3cret@h/v1 (refused)"
    assert "s3cret" not in redact_text(msg)
    assert redact_text(msg).endswith("(refused)")
    nested = {"variants": [{"llm": {"base_url": "http://a:b@h/v1"}}, ("http://c:d@h",)], "n": 3}
    out = redact(nested)
    assert out["variants"][0]["llm"]["base_url"] == f"http://{REDACTED}@h/v1"
    assert out["variants"][1] == (f"http://{REDACTED}@h",)
    assert out["n"] == 3
    assert nested["variants"][0]["llm"]["base_url"] == "http://a:b@h/v1"  # not mutated


def test_credentials_detected() -> None:
    assert url_has_credentials("http://user:pw@h/v1")
    assert url_has_credentials("http://user@h/v1")
    assert not url_has_credentials("http://h:8000/v1")


@given(
    user=st.text(st.characters(min_codepoint=97, max_codepoint=122), min_size=1, max_size=8),
    secret=st.text(st.characters(min_codepoint=65, max_codepoint=90), min_size=6, max_size=12),
)
def test_secret_never_survives(user: str, secret: str) -> None:
    url = f"http://{user}:{secret}@example.org:8000/v1?token={secret}"
    assert secret not in redact_url(url)
    assert secret not in redact_text(f"failed: {url} after 3 tries")
