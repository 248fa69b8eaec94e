"""Sinks in a process of their own: the run hands every call over and goes on while the files are written beside it.

Why: in ``stack-run`` the sinks' work (importing rerun and matplotlib, 1.3 s; the MCAP and Rerun messages of every
tick, 0.4 s; drawing summary.png, 1.2 s) ran on the run's one thread while the machine's second core idled. A
:class:`SinkProcess` is started before the run imports anything heavy, so its libraries load while the run loads
its own and plans, and its sinks keep up with the ticks.

:class:`SinkProcess` is a :class:`stack.core.records.Sink` on the run's side. ``open`` names the sinks to build
there (a factory, ``module:function``, whose module the process imports as soon as it starts); ``begin``, ``step``
and ``end_run`` send their arguments and return; ``close`` sends the metrics and returns once every sink there is
closed and its files are complete. The arguments must pickle; every record of the loop does.

- **Signals**: the sink process runs in a session of its own, so Ctrl-C at the terminal reaches the run alone, and
  it ignores SIGINT, SIGTERM and SIGHUP sent to it (a whole process group stopped at once). The run ends at a whole
  tick and closes its sinks as always, and the process writes valid files.
- **The run dies** without closing (SIGKILL): the process sees its connection end, closes its sinks as
  interrupted and exits.
- **A sink raises** there (or the factory's import, or a message does not unpickle): the process stops calling its
  sinks and reports it; a later call of the run (the first after the report arrives, ``close`` at the latest)
  raises :class:`SinkProcessError` with the traceback. ``close`` still closes every sink.
- **The process dies** (killed): the next call raises :class:`SinkProcessError` with its exit code.

Messages are pickled tuples over a socket pair. In the sink process a thread reads them from the start, so the
run is never held up by a process still importing; they are unpickled and dispatched in order by its main thread.
When none is waiting, a sink with an ``idle()`` method is given spare time: one short step of deferred work per
call, returning whether more remains (the summary renders ahead this way).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import queue
import signal
import subprocess
import sys
import threading
import traceback
from multiprocessing.connection import Connection, Pipe

FOLDER_SINKS = "stack.sinks.folder_sinks:folder_sinks"
"""The factory of a run folder's sinks (:func:`stack.sinks.folder_sinks.folder_sinks`)."""
CLOSE_POLL_S = 0.05
"""How often ``close`` looks whether the process is still alive while it waits for the files [s]."""


class SinkProcessError(RuntimeError):
    """The sink process failed: a sink raised there, or the process ended before it was closed."""


class SinkProcess:
    """The run's side of a sink process (a Sink). Start it early: its imports then overlap the run's.

    A context manager: leaving it without ``close`` ends the process (closing its sinks as interrupted when
    they were opened).
    """

    def __init__(self, factory: str):
        """Start the process; it imports the module of ``factory`` (``module:function``) at once.

        Raises OSError when no process can be started (the caller may then keep its sinks in the run).
        """
        module, _, function = factory.partition(":")
        if not module or not function:
            raise ValueError(f"sink factory {factory!r}: expected 'module:function'")
        self._function = function
        ours, theirs = Pipe(duplex=True)
        env = dict(os.environ)
        # The process must unpickle the run's objects, so it sees the modules the run sees (a checkout on
        # PYTHONPATH, a test's folder) before its own defaults.
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        try:
            self._proc = subprocess.Popen([sys.executable, "-m", __name__, str(theirs.fileno()), module],
                                          pass_fds=(theirs.fileno(),), env=env, start_new_session=True,
                                          stdin=subprocess.DEVNULL, preexec_fn=_ignore_stops)
        except BaseException:
            ours.close()
            raise
        finally:
            theirs.close()
        self._conn: Connection | None = ours
        self._opened = False
        self._failure: str | None = None

    # -- the run's side ----------------------------------------------------------------------------------------

    def open(self, **kwargs) -> None:
        """Build the sinks there: ``factory(**kwargs)``, a list of sinks."""
        if self._opened:
            raise RuntimeError("SinkProcess.open: already opened")
        self._opened = True
        self._send(("open", self._function, kwargs))

    def begin(self, context) -> None:
        self._send(("begin", context))

    def step(self, record) -> None:
        self._send(("step", record))

    def end_run(self, result, metrics: dict) -> None:
        self._send(("end_run", result, metrics))

    def close(self, metrics: dict) -> None:
        """Close the sinks there and wait until their files are complete; the process then ends.

        Raises :class:`SinkProcessError` when a sink failed earlier or the process ended too soon (the files
        of the sinks that could be closed are closed all the same).
        """
        if self._conn is None:
            return
        try:
            self._send(("close", metrics), check=False)
            while not self._conn.poll(CLOSE_POLL_S):
                if self._proc.poll() is not None and not self._conn.poll():
                    raise SinkProcessError(self._ended())
            while True:  # a failure reported since the last call comes first
                kind, *rest = self._conn.recv()
                if kind == "closed":
                    errors = rest[0]
                    break
                if self._failure is None:
                    self._failure = rest[0]
        except (EOFError, OSError) as e:
            raise SinkProcessError(self._ended()) from e
        finally:
            self._finish()
        if self._failure is not None:
            raise SinkProcessError(self._failure)
        if errors:
            raise SinkProcessError("closing the sinks failed:\n" + "\n".join(errors))

    def _send(self, message: tuple, check: bool = True) -> None:
        if self._conn is None:
            raise SinkProcessError("the sink process is closed")
        if check:
            self._check()
        try:
            self._conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))
        except OSError as e:  # a broken pipe: the process is gone
            raise SinkProcessError(self._ended()) from e

    def _check(self) -> None:
        """Raise what the process reported since the last call (a sink that raised)."""
        if self._failure is None:
            try:
                if self._conn.poll():
                    kind, *rest = self._conn.recv()
                    if kind == "failed":
                        self._failure = rest[0]
            except (EOFError, OSError) as e:  # its end is closed: the process is gone
                raise SinkProcessError(self._ended()) from e
        if self._failure is not None:
            raise SinkProcessError(self._failure)

    def _ended(self) -> str:
        with contextlib.suppress(subprocess.TimeoutExpired):
            self._proc.wait(timeout=5.0)
        code = self._proc.poll()
        return f"the sink process ended before it was closed (exit code {code}); its files may be incomplete"

    def _finish(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        try:
            self._proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()

    def __enter__(self) -> "SinkProcess":
        return self

    def __exit__(self, *exc) -> None:
        if self._conn is None:
            return
        if self._opened:  # the run never closed them: they must still leave valid files
            with contextlib.suppress(SinkProcessError):
                self.close({"interrupted": True})
        else:  # nothing opened, nothing to keep: do not wait for its imports
            self._proc.kill()
            self._finish()


# -- the sink process --------------------------------------------------------------------------------------

STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals the sink process ignores: the run decides when it ends."""


def _ignore_stops() -> None:
    """Between fork and exec: ignored signals stay ignored through exec, so no stop can land while the new
    interpreter starts, before :func:`main` could ignore them itself. (Only a system call: safe there.)"""
    for sig in STOPS:
        signal.signal(sig, signal.SIG_IGN)


def _read(conn: Connection, inbox: queue.SimpleQueue) -> None:
    """Move every message into ``inbox`` as it arrives; None once the run's end of the connection is gone."""
    try:
        while True:
            inbox.put(conn.recv_bytes())
    except (EOFError, OSError):
        inbox.put(None)


def _close_all(sinks: list, metrics: dict) -> list[str]:
    """Close every sink, each whatever the others do; one line per sink that raised."""
    errors = []
    for s in sinks:
        try:
            s.close(metrics)
        except Exception as e:  # one broken sink must not keep the others from closing
            errors.append(f"{type(s).__name__}: {type(e).__name__}: {e}")
    return errors


def serve(conn: Connection, module: str) -> bool:
    """The sink process: import ``module``, then build and call its sinks as the messages say, until closed.

    Whatever fails here (the import, a message that does not unpickle, a sink) is sent to the run, which raises
    it at its next call; the sinks are closed all the same, as the close message says or, without one, as
    interrupted. Returns whether everything went through.
    """
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    threading.Thread(target=_read, args=(conn, inbox), daemon=True).start()
    sinks: list = []
    failed = False
    try:
        factories = importlib.import_module(module)
    except Exception:
        failed = True
        _report_failure(conn, f"the sink process could not import {module}")
    spare = False  # whether a sink may have work for spare time
    while True:
        if spare and not failed and inbox.empty():
            try:
                spare = any([s.idle() for s in sinks if hasattr(s, "idle")])  # each sink one step
            except Exception:
                failed, spare = True, False
                _report_failure(conn, "a sink failed in the sink process")
            continue
        raw = inbox.get()
        if raw is None:  # the run is gone without closing
            _close_all(sinks, {"interrupted": True})
            return not failed
        try:
            kind, *args = pickle.loads(raw)
        except Exception:
            if not failed:
                _report_failure(conn, "the sink process could not read a message")
            failed = True
            continue
        if kind == "close":
            errors = _close_all(sinks, args[0])
            with contextlib.suppress(OSError):
                conn.send(("closed", errors))
            return not failed and not errors
        if failed:
            continue
        try:
            if kind == "open":
                sinks = getattr(factories, args[0])(**args[1])
            else:
                for s in sinks:
                    getattr(s, kind)(*args)
            spare = True
        except Exception:
            failed = True
            _report_failure(conn, "a sink failed in the sink process")


def _report_failure(conn: Connection, what: str) -> None:
    """Send the exception being handled to the run (which raises it at its next call)."""
    with contextlib.suppress(OSError):
        conn.send(("failed", f"{what}:\n{traceback.format_exc()}"))


def main(argv: list[str]) -> None:
    """``python -m stack.sinks.sink_process FD MODULE``: serve the run connected on file descriptor FD.

    Signals are the run's business: a stop sent to the whole process group (``docker stop``, systemd, a batch
    scheduler) must not take the files down with it, so they are ignored here, and the process ends when the
    run closes it or goes away. Ends without the interpreter's teardown once served: every file is closed
    then, and the libraries' threads and modules (0.5 s measured) would only keep the run waiting. Exit code 1
    when something failed: the run has the traceback (on stderr only what ``serve`` itself did not catch).
    """
    _ignore_stops()
    conn = Connection(int(argv[0]))
    ok = False
    try:
        ok = serve(conn, argv[1])
    except BaseException:
        traceback.print_exc()
    finally:
        conn.close()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0 if ok else 1)


if __name__ == "__main__":
    main(sys.argv[1:])
