"""Keep secrets out of everything cognav writes: URLs lose their credentials and key-like
query parameters before they reach a log line, a trace, ``suite.yaml`` or the HTML report.

Use :func:`redact_url` on one URL, :func:`redact_text` on free text that may contain URLs
(error messages, log lines), and :func:`redact` on a nested JSON-like value (a suite, a
config dump) — it returns a redacted copy and never mutates its argument.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

#: What replaces a secret.
REDACTED = "***"

#: Query parameter names (lower case) whose values are treated as secrets.
_SECRET_QUERY_KEYS = re.compile(r"(key|token|secret|password|passwd|pwd|auth|signature|sig)")

#: A URL inside free text: scheme://… up to whitespace or a quote/bracket.
_URL_IN_TEXT = re.compile(r"[A-Za-z][A-Za-z0-9+.\-]*://[^\s'\"<>()\[\]{}]+")


def url_has_credentials(url: str) -> bool:
    """True when ``url`` carries ``user[:password]@`` in its authority part."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return "@" in url
    return "@" in parts.netloc


def redact_url(url: str) -> str:
    """``url`` with any ``user:password@`` and secret-looking query values replaced by ``***``.

    ``http://me:pw@host:8000/v1?api_key=abc&x=1`` → ``http://***@host:8000/v1?api_key=***&x=1``.
    A string that does not parse as a URL is returned with everything before an ``@`` hidden.
    """
    try:
        parts = urlsplit(url)
        netloc = parts.netloc
        if "@" in netloc:
            netloc = f"{REDACTED}@{netloc.rsplit('@', 1)[1]}"
        query = parts.query
        if query:
            pairs = parse_qsl(query, keep_blank_values=True)
            query = urlencode(
                [(k, REDACTED if _SECRET_QUERY_KEYS.search(k.lower()) else v) for k, v in pairs],
                safe="*",
            )
        return urlunsplit((parts.scheme, netloc, parts.path, query, parts.fragment))
    except ValueError:
        return f"{REDACTED}@{url.rsplit('@', 1)[1]}" if "@" in url else url


def redact_text(text: str) -> str:
    """``text`` with every URL in it passed through :func:`redact_url`."""
    return _URL_IN_TEXT.sub(lambda m: redact_url(m.group(0)), text)


def redact(value: Any) -> Any:
    """A copy of a nested JSON-like ``value`` (dicts, lists, tuples, strings) with every string
    passed through :func:`redact_text`. Other leaves are returned unchanged."""
    if isinstance(value, str):
        return redact_text(value)
    if isinstance(value, Mapping):
        return {k: redact(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(redact(v) for v in value)
    return value
