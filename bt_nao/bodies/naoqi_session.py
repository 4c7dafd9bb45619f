"""A libqi session to one NAO: connect, fetch the services a body needs, and reconnect.

``open()`` blocks (it runs before the first tick) and raises ``NaoqiError`` naming the URL and,
for a missing service, the service. Once running, ``lost()`` tells whether the link dropped and
``poll_reconnect()`` drives a new connection without blocking: one attempt at a time, a new
attempt ``RECONNECT_PERIOD`` wall seconds after a failed one.

URLs: ``tcp://IP:9559`` (NAOqi 2.1 to 2.8, no authentication) or ``tcps://IP:9503`` (NAOqi 2.9:
TLS with a user and a token, the robot's password, sent through libqi's client authenticator).
"""

from __future__ import annotations

import contextlib
import logging
import re
import time

from bt_nao.comms.link import RateLimitedLog
from bt_nao.errors import InputError

log = logging.getLogger(__name__)

SERVICES = ("ALMotion", "ALMemory", "ALSonar", "ALRobotPosture")
CONNECT_TIMEOUT = 5.0  # wall seconds that open() waits for the robot
RECONNECT_PERIOD = 1.0  # wall seconds between two reconnection attempts
_URL = re.compile(r"^(tcps?)://([A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(\d{1,5})$")


class NaoqiError(RuntimeError):
    """The robot is unreachable, or lacks a service the body needs."""


def qi_error_text(error: object) -> str:
    """The first line of a libqi error (some carry a multi-line trace of its C++ sources)."""
    lines = str(error).strip().splitlines()
    return lines[0].strip() if lines else type(error).__name__


def check_url(url: str, user: str | None = None, token: str | None = None) -> str:
    """``url`` if it is ``tcp://HOST:PORT`` or ``tcps://HOST:PORT`` (with a token for tcps);
    InputError naming the flag otherwise."""
    match = _URL.match(url or "")
    if not match or not 0 < int(match.group(3)) < 65536:
        raise InputError(f"--url {url!r}: must be tcp://HOST:PORT (NAOqi 2.1-2.8, port 9559) "
                         "or tcps://HOST:PORT (NAOqi 2.9, port 9503)")
    if match.group(1) == "tcps" and not token:
        raise InputError(f"--token: a tcps:// URL ({url}) needs the robot's user and token (NAOqi 2.9)")
    if match.group(1) == "tcps" and not user:
        raise InputError(f"--user: a tcps:// URL ({url}) needs a user name (NAOqi 2.9; usually 'nao')")
    return url


def exit_process(code: int) -> None:
    """End a process that used libqi with ``code``, now: stdio flushed, the interpreter's
    finalisation skipped. libqi's C++ objects (sessions, the services' Python objects they hold)
    can abort the process when they are torn down during finalisation, turning a clean exit into
    SIGABRT; everything that matters (files, the robot's rest) is done before this is called."""
    import os
    import sys

    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


class _Authenticator:
    """What libqi asks a client for on a NAOqi 2.9 connection: ``initialAuthData``."""

    def __init__(self, user: str, token: str) -> None:
        self._data = {"user": user, "token": token}

    def initialAuthData(self) -> dict[str, str]:  # noqa: N802  (libqi's name)
        return dict(self._data)


class _AuthenticatorFactory:
    def __init__(self, user: str, token: str) -> None:
        self.user, self.token = user, token

    def newAuthenticator(self) -> _Authenticator:  # noqa: N802  (libqi's name)
        return _Authenticator(self.user, self.token)


def load_qi():
    """The qi module, its log quieted; NaoqiError when libqi is not installed."""
    try:
        import qi  # imported late: only a NAOqi body needs libqi
    except ImportError:
        raise NaoqiError("libqi is not installed: pip install 'bt-nao[naoqi]' (the qi package)") from None

    qi.logging.setLevel(qi.logging.ERROR)  # libqi's own start-up chatter is not ours to show
    return qi


class NaoqiSession:
    """See the module docstring. ``services`` maps a name of ``SERVICES`` to its proxy."""

    def __init__(self, url: str, user: str | None = None, token: str | None = None,
                 services: tuple[str, ...] = SERVICES) -> None:
        self.url = check_url(url, user, token)
        self.user, self.token = user, token
        self.names = services
        self.services: dict[str, object] = {}
        self._session = None
        self._pending = None  # (session, connect future, {name: service future} | None)
        self._next_attempt = 0.0
        self.reconnects = 0
        self._warn = RateLimitedLog(interval=10.0, logger=log)

    def _new_session(self):
        qi = load_qi()
        session = qi.Session()
        if self.url.startswith("tcps://"):
            session.setClientAuthenticatorFactory(_AuthenticatorFactory(self.user or "", self.token or ""))
        return session

    def open(self, timeout: float = CONNECT_TIMEOUT) -> dict[str, object]:
        """Connect and fetch every service (blocking); NaoqiError naming what failed."""
        session = self._new_session()
        try:
            session.connect(self.url, _async=True).value(int(timeout * 1000))
        except RuntimeError as exc:
            raise NaoqiError(f"NAOqi at {self.url}: unreachable ({qi_error_text(exc)})") from None
        services = {}
        for name in self.names:
            try:
                services[name] = session.service(name, _async=True).value(int(timeout * 1000))
            except RuntimeError as exc:
                session.close()
                raise NaoqiError(f"NAOqi at {self.url}: service {name} missing ({qi_error_text(exc)})") from None
        self._session, self.services = session, services
        return services

    def lost(self) -> bool:
        """True when the link has dropped (or was never opened)."""
        return self._session is None or not self._session.isConnected()

    def drop(self) -> None:
        """Forget the dropped link; ``poll_reconnect`` then builds a new one."""
        if self._session is not None:
            with contextlib.suppress(RuntimeError):
                self._session.close()
        self._session, self.services = None, {}

    def poll_reconnect(self) -> dict[str, object] | None:
        """Advance the reconnection without blocking: the services once connected, else None."""
        if self._pending is None:
            if time.monotonic() < self._next_attempt:
                return None
            session = self._new_session()
            self._pending = (session, session.connect(self.url, _async=True), None)
        session, connecting, fetching = self._pending
        if not connecting.isFinished():
            return None
        if connecting.hasError():
            return self._failed(session, connecting.error())
        if fetching is None:
            fetching = {name: session.service(name, _async=True) for name in self.names}
            self._pending = (session, connecting, fetching)
        if not all(f.isFinished() for f in fetching.values()):
            return None
        for name, f in fetching.items():
            if f.hasError():
                return self._failed(session, f"service {name}: {f.error()}")
        self._pending = None
        self._session = session
        self.services = {name: f.value() for name, f in fetching.items()}
        self.reconnects += 1
        log.warning("NAOqi at %s: reconnected", self.url)
        return self.services

    def _failed(self, session, error: str) -> None:
        self._warn.warning("reconnect", "NAOqi at %s: still unreachable: %s", self.url, qi_error_text(error))
        with contextlib.suppress(RuntimeError):
            session.close()
        self._pending = None
        self._next_attempt = time.monotonic() + RECONNECT_PERIOD
        return None

    def close(self) -> None:
        self.drop()
        if self._pending is not None:
            with contextlib.suppress(RuntimeError):
                self._pending[0].close()
            self._pending = None
