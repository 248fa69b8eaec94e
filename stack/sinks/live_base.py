"""What the live viewers share: their host, which of them a run asks for, the error that means "the run goes on
without this one", its one line. Light to import: the command line reads it before anything heavy."""

from __future__ import annotations

from dataclasses import dataclass

HOST = "127.0.0.1"
"""Every live server binds loopback only."""
DEFAULT_VIEW_PORT = 9876
"""Rerun's own default viewer port, so ``--view`` finds a viewer the user already has open."""
DEFAULT_SERVE_PORT = 9090
"""Rerun's own default web viewer port."""
DEFAULT_FOXGLOVE_PORT = 8765
"""The Foxglove WebSocket default, what Foxglove's Open connection dialog suggests."""


@dataclass(frozen=True, slots=True)
class LiveConfig:
    """Which live viewers a run streams to; each on 127.0.0.1, None for none."""

    view_port: int | None = None
    """gRPC port of the native Rerun viewer to start, or to reuse when one listens there already."""
    serve_port: int | None = None
    """HTTP port to serve the Rerun web viewer on (its gRPC server takes a free port)."""
    foxglove_port: int | None = None
    """Port of the Foxglove WebSocket server (0: one the system picks)."""

    @property
    def enabled(self) -> bool:
        """Whether any live viewer is asked for."""
        return self.view_port is not None or self.serve_port is not None or self.foxglove_port is not None


class LiveUnavailable(Exception):
    """A live viewer or server could not be started; the run goes on without it (the message says why)."""


def one_line(e: BaseException) -> str:
    """An exception's text on one line (the SDKs' messages can span several)."""
    return " ".join(str(e).split()) or type(e).__name__
