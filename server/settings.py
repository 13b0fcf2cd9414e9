"""Every limit and switch of the server, in one object.

Defaults are what a course needs; each can be overridden by an environment
variable ``QUATLAB_<NAME>`` (upper case) or by the matching ``quatlab serve``
flag (``--max-body-bytes`` ...). ``quatlab serve --help`` lists them all, with
their defaults. A flag beats the environment, the environment beats the
default::

    QUATLAB_MAX_VIEW_CLIENTS=400 quatlab serve --workers 2 --render-queue 128

The flags are generated from the fields below (``add_arguments``), so a new
field is a new flag and a new variable with nothing else to write. With
``--workers N`` the settings reach the worker processes as ``QUATLAB_*``
variables (``to_env``): each worker builds the same ``Settings`` from them.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field, fields

#: Prefix of the environment variables (``QUATLAB_MAX_BODY_BYTES``...).
ENV_PREFIX = "QUATLAB_"


@dataclass(frozen=True)
class Settings:
    #: Largest accepted request body (413 beyond).
    max_body_bytes: int = field(default=4 * 1024 * 1024, metadata={"help": "largest request body in bytes (413 beyond)"})
    #: Most ops in one POST /batch (413 beyond).
    max_batch_ops: int = field(default=10_000, metadata={"help": "most ops in one /batch request (413 beyond)"})
    #: Largest image side in pixels (413 beyond); smallest is fixed at 16 (422 below).
    max_image_side: int = field(default=2048, metadata={"help": "largest rendered image side in pixels (413 beyond)"})
    #: Render jobs waiting for the GL thread before new ones get 503.
    render_queue: int = field(default=64, metadata={"help": "render jobs that may wait before new ones get 503"})
    #: Longest wait for one frame, queueing included, before it fails with 503.
    render_timeout_s: float = field(default=30.0, metadata={"help": "seconds one render may take, queueing included, before a 503"})
    #: Largest WebSocket message from a client.
    ws_max_message_bytes: int = field(default=64 * 1024, metadata={"help": "largest WebSocket message from a client, in bytes (close 1009 beyond)"})
    #: Messages per second a view client may send (averaged over a second).
    ws_max_messages_per_s: int = field(default=1000, metadata={"help": "WebSocket messages per second per view client (close 1008 beyond)"})
    #: Bytes (characters of text) per second a view client may send, averaged
    #: over a second: bounds what one client can make the server parse and hold.
    ws_max_bytes_per_s: int = field(default=256 * 1024, metadata={"help": "WebSocket bytes per second per view client (close 1008 beyond)"})
    #: Seconds between WebSocket pings; a client that does not answer one within
    #: as long, or takes no frame for twice as long, is dropped (a laptop that
    #: closed its lid, a page that stopped reading).
    ws_ping_interval_s: float = field(default=20.0, metadata={"help": "seconds between WebSocket pings; no pong within as long (or no frame taken for twice as long) drops the client"})
    #: Draw + encode time a moving live-view frame may take; the view picks each frame's
    #: size and anti-aliasing to fit it (server/view/budget.py).
    view_frame_budget_ms: float = field(default=4.0, metadata={"help": "draw + encode milliseconds a moving live-view frame may take (its size follows)"})
    #: Messages per second all live views of a process are read at, together; a client
    #: above its fair share is read more slowly (server/view/budget.py).
    view_max_messages_per_s: int = field(default=10_000, metadata={"help": "WebSocket messages per second for all live views of a process together"})
    #: Concurrent live-view connections per process.
    max_view_clients: int = field(default=256, metadata={"help": "concurrent live-view connections per process (close 1013 beyond)"})
    #: Open connections (HTTP and WebSocket) per process, kept below the file descriptor
    #: limit; beyond it the connection that waited longest for a request is closed, or (all
    #: busy) the newcomer gets 503 (server/netguard.py).
    max_connections: int = field(default=1000, metadata={"help": "open connections per process (kept below the descriptor limit); beyond: an idle one is closed, or 503"})
    #: Open connections from one client address (generous: a lecture hall behind one NAT
    #: address is one address; raise it for a bigger hall).
    # 600: a 200-seat hall behind one NAT address is one client address (a view's WebSocket and
    # a page's keep-alive HTTP connections each); 200 refused the bench's 200 followers of one hall.
    max_connections_per_address: int = field(default=600, metadata={"help": "open connections from one client address (503 beyond)"})
    #: Seconds a request's headers may take, from the connection's start or the previous answer.
    header_timeout_s: float = field(default=10.0, metadata={"help": "seconds a request's headers may take to arrive (the connection is closed beyond)"})
    #: Seconds a live view (not a follower) may wait before its first message.
    ws_first_message_s: float = field(default=30.0, metadata={"help": "seconds a live view may stay silent after connecting (close 1008 beyond; followers exempt)"})
    #: Bytes a WebSocket may have waiting to be sent (pongs included) before it is dropped.
    ws_max_queued_bytes: int = field(default=1024 * 1024, metadata={"help": "bytes a WebSocket may have waiting to be sent, pongs included (dropped beyond)"})
    #: Worker processes for heavy requests (large /batch and blend bodies, grading), at a
    #: lower OS priority than the server: all but one core by default.
    work_processes: int = field(default=max(1, (os.cpu_count() or 2) - 1), metadata={"help": "worker processes for heavy requests (large /batch, grading), at lower priority"})
    #: Heavy requests that may wait for a worker before new ones get 503.
    work_queue: int = field(default=32, metadata={"help": "heavy requests that may wait for a worker before new ones get 503"})
    #: Heavy requests one client address may have waiting or running before it gets 429
    #: (generous: a lecture hall behind one NAT address is one address).
    work_per_address: int = field(default=24, metadata={"help": "heavy requests one client address may have waiting or running (429 beyond)"})
    #: Seconds without a request before an idle keep-alive connection is closed.
    keep_alive_s: float = field(default=5.0, metadata={"help": "seconds an idle keep-alive connection is kept open"})
    #: Seconds a request body may take to arrive in full (a slow upload is cut with 408).
    body_timeout_s: float = field(default=15.0, metadata={"help": "seconds a request body may take to arrive (408 beyond)"})
    #: Host names this server answers to (comma-separated; empty: any well-formed name).
    #: A deployment on a public name sets it: other names get 400 (DNS rebinding, forged links).
    allowed_hosts: str = field(default="", metadata={"help": "comma-separated host names this server answers to (empty: any well-formed one; 400 for others)"})
    #: Allowed WebSocket Origins besides the serving host ("*" allows any).
    allowed_origins: str = field(default="", metadata={"help": "comma-separated extra WebSocket origins ('*' for any)"})
    #: CORS origins for the REST API (empty: CORS off).
    cors_origins: str = field(default="", metadata={"help": "comma-separated CORS origins for the API ('*' for any; empty: off)"})
    #: Who may show the pages in a frame (CSP frame-ancestors), e.g. "'self' https://lms.example.edu".
    frame_ancestors: str = field(default="'self'", metadata={"help": "CSP frame-ancestors: who may embed the pages in a frame"})
    #: Where rooms of presenting and following live: "" this process, or a Redis URL shared by all.
    broadcast: str = field(default="", metadata={"help": "rooms shared by every process through this Redis server, e.g. redis://127.0.0.1:6379/0 (empty: this process only; see docs/presenting.md)"})
    #: A hosted grader (docs/grading.md): with a token, the API answers only its holder
    #: (Authorization: Bearer ...) besides GET /version, /grade/suites and cases.
    grader_token: str = field(default="", metadata={"help": "hosted grader: reference answers and grading need this bearer token (prefer the variable: flags show in ps)"})
    #: Seconds in-flight requests get to finish on shutdown (Ctrl-C, SIGTERM).
    shutdown_timeout_s: float = field(default=10.0, metadata={"help": "seconds in-flight requests get to finish on shutdown"})

    def __post_init__(self):
        # A zero or negative limit is always a typo; say which one at startup,
        # not as a strange failure under load.
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(f.default, (int, float)) and not isinstance(value, bool):
                if not isinstance(value, (int, float)) or not value > 0:
                    raise ValueError(f"setting {f.name} must be a positive number, got {value!r}")
        from .view.broker import check_url  # a typo in the broker's URL, said at startup
        check_url(self.broadcast)

    @classmethod
    def from_env(cls, env=None, **overrides) -> "Settings":
        """Defaults, then QUATLAB_* environment variables, then explicit overrides (None: not given)."""
        env = os.environ if env is None else env
        values = {}
        for f in fields(cls):
            raw = env.get(env_name(f.name))
            if raw is not None:
                values[f.name] = _convert(f, raw, env_name(f.name))
        values.update({k: v for k, v in overrides.items() if v is not None})
        return dataclasses.replace(cls(), **values)


def env_name(name: str) -> str:
    """The environment variable of a setting: ``max_body_bytes`` -> ``QUATLAB_MAX_BODY_BYTES``."""
    return ENV_PREFIX + name.upper()


def _convert(f, raw: str, where: str):
    kind = type(f.default)
    try:
        return kind(raw)
    except ValueError:
        raise ValueError(f"{where} must be {'a whole number' if kind is int else 'a number'}, got {raw!r}") from None


def add_arguments(parser) -> None:
    """Add one ``--flag`` per setting to an argparse parser (default None: not given)."""
    group = parser.add_argument_group(
        "limits and security", f"each flag can also be set by the environment variable {ENV_PREFIX}<NAME>")
    for f in fields(Settings):
        kind = type(f.default)
        group.add_argument(
            "--" + f.name.replace("_", "-"), dest=f.name, default=None,
            type=kind, metavar=("N" if kind is int else "S" if kind is float else "TEXT"),
            help=f"{f.metadata['help']} (default {f.default!r}; {env_name(f.name)})".replace("%", "%%"))


def from_args(args, env=None) -> Settings:
    """The settings of a parsed command line: flags given, else the environment, else defaults."""
    return Settings.from_env(env, **{f.name: getattr(args, f.name, None) for f in fields(Settings)})


def to_env(settings: Settings) -> dict[str, str]:
    """The ``QUATLAB_*`` variables that make ``Settings.from_env()`` rebuild ``settings``."""
    return {env_name(f.name): str(getattr(settings, f.name)) for f in fields(settings)}


def uvicorn_options(settings: Settings) -> dict:
    """The uvicorn options that enforce ``settings`` in the protocol layer (``quatlab serve`` uses them).

    Tests and benchmarks that run uvicorn themselves pass these too, so they
    exercise the server as deployed.
    """
    from . import netguard  # it imports uvicorn: only where uvicorn runs

    return {
        "ws_max_size": settings.ws_max_message_bytes,  # larger: close 1009 before it is read
        # Frames are JPEG/PNG, already compressed: deflating them again would cost
        # ~1 ms of the event loop per 640x480 frame to save ~10% of the bytes.
        "ws_per_message_deflate": False,
        # A client that answers no ping within as long (a closed laptop, a page
        # that stopped reading) is dropped, and its send that waits fails.
        "ws_ping_interval": settings.ws_ping_interval_s,
        "ws_ping_timeout": settings.ws_ping_interval_s,
        # On SIGTERM/Ctrl-C: stop accepting, close live views (1012 "service
        # restart"), let HTTP requests in flight finish for up to this long.
        "timeout_graceful_shutdown": settings.shutdown_timeout_s,
        # Connection limits, header deadline, frame counting: the guarded protocols
        # (server/netguard.py; they replace uvicorn's limit_concurrency, whose 503 was
        # plain text and counted idle connections that never spoke).
        **netguard.protocols(settings),
        # An idle keep-alive connection is closed after this long (slow headers and
        # slow bodies: see server/middleware.py and deploy/nginx.conf).
        "timeout_keep_alive": settings.keep_alive_s,
    }
