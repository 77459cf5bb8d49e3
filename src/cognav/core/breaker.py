"""A circuit breaker: stop calling a server that keeps failing, for a cool-down.

A dead or hung server otherwise costs ``(retries + 1) x timeout`` at every decision. The
:class:`CircuitBreaker` counts consecutive failed attempts against one endpoint; after
``failure_threshold`` of them it *opens*: :meth:`CircuitBreaker.allow` answers False for
``cooldown_s`` seconds, so the caller fails fast (:class:`CircuitOpenError`) and falls back
at once. After the cool-down one trial attempt is let through (*half-open*): a success closes
the circuit, a failure opens it again for another cool-down. Each opening is logged once
(``logging.warning``, the endpoint redacted by :func:`cognav.core.redact.redact_url`).

It knows nothing about HTTP: any client (the OpenAI-compatible LLM client, the VLM through
it, :class:`cognav.perception.remote.RemoteDetector`) calls :meth:`~CircuitBreaker.allow`
before an attempt and :meth:`~CircuitBreaker.record_success` /
:meth:`~CircuitBreaker.record_failure` after it. The clock is injectable (``clock() ->
seconds``, monotonic), so tests need no sleeps. Thread-safe.

It lives in :mod:`cognav.core` so that every layer may use it (perception depends on core
only). :meth:`~CircuitBreaker.refusal` builds the breaker's ``error`` class, a
:class:`CircuitOpenError` by default; a client whose callers expect its own error family
passes a subclass (the LLM client's is also an ``LLMError``).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Literal

from cognav.core.errors import CognavError
from cognav.core.redact import redact_text, redact_url

__all__ = ["BreakerState", "CircuitBreaker", "CircuitOpenError"]

logger = logging.getLogger(__name__)

BreakerState = Literal["closed", "open", "half_open"]


class CircuitOpenError(CognavError):
    """A call refused without contacting the server: its circuit is open (cooling down)."""


class CircuitBreaker:
    """Consecutive-failure circuit breaker for one endpoint (see the module docstring).

    Args:
        endpoint: the server's URL (or any name); only its redacted form is kept.
        failure_threshold: consecutive failed attempts that open the circuit (>= 1); 0
            disables the breaker (it never opens).
        cooldown_s: seconds the circuit stays open before a trial attempt (> 0).
        clock: monotonic time in seconds (default :func:`time.monotonic`).
        what: the kind of server, for the log line (``"LLM server"``, ``"VLM server"``).
        error: the class :meth:`refusal` builds (a :class:`CircuitOpenError` subclass).

    Raises:
        ValueError: a negative threshold or a cool-down that is not > 0.
    """

    def __init__(
        self,
        endpoint: str,
        *,
        failure_threshold: int = 3,
        cooldown_s: float = 60.0,
        clock: Callable[[], float] = time.monotonic,
        what: str = "LLM server",
        error: type[CircuitOpenError] = CircuitOpenError,
    ) -> None:
        if failure_threshold < 0:
            raise ValueError(f"failure_threshold must be >= 0, got {failure_threshold}")
        if not cooldown_s > 0.0:
            raise ValueError(f"cooldown_s must be > 0, got {cooldown_s}")
        self.endpoint = redact_url(endpoint)
        self.failure_threshold = int(failure_threshold)
        self.cooldown_s = float(cooldown_s)
        self.what = what
        self.error = error
        self._clock = clock
        self._lock = threading.Lock()
        self._failures = 0
        self._opened_at: float | None = None
        self._trial = False
        #: How many times the circuit has opened.
        self.openings = 0
        #: Attempts refused while open.
        self.refused = 0

    @property
    def enabled(self) -> bool:
        """False when ``failure_threshold`` is 0 (the breaker never opens)."""
        return self.failure_threshold > 0

    @property
    def state(self) -> BreakerState:
        """``closed`` (calls go through), ``open`` (refused until the cool-down ends) or
        ``half_open`` (the cool-down is over: the next attempt is a trial)."""
        with self._lock:
            return self._state_locked()

    def _state_locked(self) -> BreakerState:
        if self._opened_at is None:
            return "closed"
        if self._trial or self._clock() - self._opened_at >= self.cooldown_s:
            return "half_open"
        return "open"

    @property
    def consecutive_failures(self) -> int:
        """Failed attempts since the last success."""
        with self._lock:
            return self._failures

    def retry_in(self) -> float:
        """Seconds until the next trial attempt is allowed (0 when not open)."""
        with self._lock:
            if self._opened_at is None or self._trial:
                return 0.0
            return max(0.0, self.cooldown_s - (self._clock() - self._opened_at))

    def allow(self) -> bool:
        """Whether an attempt may go to the server now.

        Closed: True. Open: False (counted in :attr:`refused`). Half-open: True for one
        trial attempt; further attempts are refused until that trial is recorded.
        """
        with self._lock:
            state = self._state_locked()
            if state == "closed":
                return True
            if state == "half_open" and not self._trial:
                self._trial = True
                return True
            self.refused += 1
            return False

    def record_success(self) -> None:
        """The server answered: close the circuit and reset the failure count."""
        with self._lock:
            was_open = self._opened_at is not None
            self._failures = 0
            self._opened_at = None
            self._trial = False
        if was_open:
            logger.info("%s: %s answers again; circuit closed", self.endpoint, self.what)

    def record_failure(self, why: str = "") -> None:
        """An attempt failed (transport error, timeout, HTTP 5xx, unusable body): count it;
        open the circuit at the threshold, or re-open it when a trial attempt failed."""
        with self._lock:
            self._failures += 1
            if not self.enabled:
                return
            trial_failed = self._trial
            if not trial_failed and (
                self._opened_at is not None or self._failures < self.failure_threshold
            ):
                return
            self._opened_at = self._clock()
            self._trial = False
            self.openings += 1
            failures = self._failures
        logger.warning(
            "%s: %s failed %d time%s in a row%s; skipping it for %.0f s (calls fail fast and "
            "fall back)",
            self.endpoint,
            self.what,
            failures,
            "" if failures == 1 else "s",
            f" (last: {redact_text(why[:160])})" if why else "",
            self.cooldown_s,
        )

    def refusal(self) -> CircuitOpenError:
        """The error a refused attempt raises (names the endpoint and the wait)."""
        return self.error(
            f"{self.endpoint}: circuit open after {self.consecutive_failures} consecutive "
            f"failures; not calling the {self.what} for another {self.retry_in():.0f} s"
        )
