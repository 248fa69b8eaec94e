"""Live viewing of a run (``stack-run --view``, ``--serve``, ``--foxglove``): what to start, and the started viewers.

The run's files are written exactly as without them; the live viewers are further outlets of the same sinks. The
Rerun recording streams into every Rerun process besides ``recording.rrd`` (one recording, so one blueprint and
one set of log calls), and the MCAP sink mirrors its channels and messages to the Foxglove server. A viewer that
cannot start, or a port that is taken, is one notice and the run goes on without that viewer; so is a viewer
that goes away during the run (reported by the sink when it closes). Not covered: a Rerun viewer that stays
alive but stops reading (suspended with Ctrl-Z, hung) holds up the end of the run, because Rerun's
``disconnect`` waits for it before it writes the file's footer; closing that viewer lets the run finish.

Lifetimes: the native viewer (``--view``) outlives stack-run, its window is the user's to close. The web viewer's
server (``--serve``) and the Foxglove server hold the run only while stack-run does; the CLI keeps them up after
the run for as long as the user asks (``--linger``), then :meth:`LiveSession.close` stops them.
"""

from __future__ import annotations

from typing import Callable

from stack.sinks.foxglove_server import FoxgloveServer
from stack.sinks.live_base import LiveConfig, LiveUnavailable
from stack.sinks.rerun_viewer import RerunProcess, serve_web_viewer, spawn_viewer

class LiveSession:
    """The live viewers of one run, started when constructed; a context manager that closes them.

    ``addresses`` holds one line per viewer that started, saying what to open (the CLI prints them); every
    viewer that did not start has had its one line through ``notice``.
    """

    def __init__(self, config: LiveConfig, notice: Callable[[str], None] = lambda s: None):
        self.notice = notice
        """Where one-line reports of a viewer that failed or went away go (the CLI: stderr)."""
        self.addresses: list[str] = []
        """What to open, one line per started viewer."""
        self.foxglove: FoxgloveServer | None = None
        """The Foxglove WebSocket server, if it started."""
        self._viewer: RerunProcess | None = None
        self._web: RerunProcess | None = None
        urls = []
        if config.view_port is not None:
            try:
                url, self._viewer = spawn_viewer(config.view_port)
                urls.append(url)
                how = "started" if self._viewer is not None else "already running"
                self.addresses.append(f"Rerun viewer ({how}): streaming to {url}")
            except LiveUnavailable as e:
                notice(str(e))
        if config.serve_port is not None:
            try:
                page, self._web = serve_web_viewer(config.serve_port)
                urls.append(self._web.url)
                self.addresses.append(f"Rerun web viewer: open {page}")
            except LiveUnavailable as e:
                notice(str(e))
        self.rerun_urls: tuple[str, ...] = tuple(urls)
        """gRPC URLs the Rerun recording streams to besides its file."""
        if config.foxglove_port is not None:
            try:
                self.foxglove = FoxgloveServer(config.foxglove_port, notice)
                self.addresses.append(f"Foxglove: open connection {self.foxglove.url} (Foxglove WebSocket)")
            except LiveUnavailable as e:
                notice(str(e))

    @property
    def serving(self) -> bool:
        """Whether a server holds the run for viewers to open after it (the web viewer, Foxglove)."""
        return self._web is not None or self.foxglove is not None

    def close(self) -> None:
        """Stop the servers; leave a native viewer that was started open. Safe to call twice."""
        try:
            if self._web is not None:
                self._web.stop()
                self._web = None
        finally:
            if self.foxglove is not None:
                self.foxglove.close()
                self.foxglove = None
            if self._viewer is not None:
                self._viewer.detach()
                self._viewer = None

    def __enter__(self) -> "LiveSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
