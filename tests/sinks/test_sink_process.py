"""The sink process: every call reaches its sinks in order and intact, failures there surface here, and files are
closed whatever happens to either side."""

from __future__ import annotations

import os
import pickle
import signal
import textwrap
import time

import pytest

from stack.sinks.memory import MemorySink
from stack.sinks.sink_process import SinkProcess, SinkProcessError

# A factory module written for each test into a folder on sys.path: the sink process sees the same path.
FACTORIES = textwrap.dedent('''
    import pickle
    from pathlib import Path


    class Recorder:
        """Keeps every call, and at close writes them (pickled) to ``path``."""

        def __init__(self, path, fail_at=None, fail_close=False, fail_idle=False):
            self.path, self.fail_at, self.fail_close, self.fail_idle = Path(path), fail_at, fail_close, fail_idle
            self.calls = []

        def idle(self):
            if self.fail_idle:
                raise RuntimeError("spare time went wrong")
            return False

        def begin(self, context):
            self.calls.append(("begin", context))

        def step(self, record):
            if record.k == self.fail_at:
                raise OSError(f"no space left at tick {record.k}")
            self.calls.append(("step", record))

        def end_run(self, result, metrics):
            self.calls.append(("end_run", result, metrics))

        def close(self, metrics):
            self.calls.append(("close", metrics))
            self.path.write_bytes(pickle.dumps(self.calls))
            if self.fail_close:
                raise OSError("the disk went away")


    def recorders(folder, fail_at=None, fail_close=False, fail_idle=False):
        folder = Path(folder)
        return [Recorder(folder / "first.pkl", fail_at, fail_close, fail_idle), Recorder(folder / "second.pkl")]
''')


@pytest.fixture()
def factory(tmp_path, monkeypatch):
    """The factory's name, ``module:function``, importable here and in the sink process."""
    lib = tmp_path / "lib"
    lib.mkdir()
    name = f"sink_factories_{os.getpid()}_{time.monotonic_ns()}"
    (lib / f"{name}.py").write_text(FACTORIES, encoding="utf-8")
    monkeypatch.syspath_prepend(str(lib))
    return f"{name}:recorders"


def _calls(path):
    return pickle.loads(path.read_bytes())


def _same(a, b) -> bool:
    """Equal as data (the records hold arrays, whose == is elementwise); lists item by item, since objects
    that the sent items share arrive as copies of their own."""
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    return pickle.dumps(a) == pickle.dumps(b)


def test_every_call_arrives_in_order_and_intact_before_close_returns(tmp_path, factory, session, drive):
    with SinkProcess(factory) as process:
        process.open(folder=tmp_path)
        drive([process], session)  # ends with close: the files must be there when it returns
    memory = MemorySink()
    drive([memory], session)
    for name in ("first.pkl", "second.pkl"):
        calls = _calls(tmp_path / name)
        assert [c[0] for c in calls] == (["begin"] + ["step"] * len(session.records["open_loop"]) + ["end_run"]
                                         + ["step"] * len(session.records["closed_loop"]) + ["end_run", "close"])
        assert _same(calls[0][1], memory.context)
        assert _same([c[1] for c in calls if c[0] == "step"], memory.records)
        assert _same([c[1] for c in calls if c[0] == "end_run"], list(memory.results.values()))
        assert calls[-1][1] == session.metrics


def test_a_sink_that_raises_there_raises_here_and_every_sink_is_still_closed(tmp_path, factory, session, drive):
    with SinkProcess(factory) as process:
        process.open(folder=tmp_path, fail_at=5)
        with pytest.raises(SinkProcessError, match="no space left at tick 5"):
            drive([process], session)
    # The failure stopped the calls at tick 5; both sinks were closed, with the metrics the close sent.
    first, second = _calls(tmp_path / "first.pkl"), _calls(tmp_path / "second.pkl")
    assert [c[1].k for c in first if c[0] == "step"] == [0, 1, 2, 3, 4]
    assert first[-1][0] == "close" and second[-1][0] == "close"


def test_a_sink_that_fails_to_close_is_named_and_the_others_close(tmp_path, factory, session, drive):
    with SinkProcess(factory) as process:
        process.open(folder=tmp_path, fail_close=True)
        with pytest.raises(SinkProcessError, match="Recorder: OSError: the disk went away"):
            drive([process], session)
    assert _calls(tmp_path / "second.pkl")[-1] == ("close", session.metrics)


def test_a_process_that_dies_is_reported_with_its_exit_code(tmp_path, factory, session):
    process = SinkProcess(factory)
    process.open(folder=tmp_path)
    process.begin(session.context)
    process._proc.kill()
    process._proc.wait()
    with pytest.raises(SinkProcessError, match=r"ended before it was closed \(exit code -9\)"):
        for record in session.records["open_loop"]:
            process.step(record)
        process.close(session.metrics)


def test_a_run_that_disappears_leaves_its_sinks_closed_as_interrupted(tmp_path, factory, session):
    process = SinkProcess(factory)
    process.open(folder=tmp_path)
    process.begin(session.context)
    process.step(session.records["open_loop"][0])
    process._conn.close()  # what the kernel does for a run that is killed outright
    assert process._proc.wait(timeout=60) == 0
    calls = _calls(tmp_path / "first.pkl")
    assert [c[0] for c in calls] == ["begin", "step", "close"] and calls[-1][1] == {"interrupted": True}


def test_leaving_it_unopened_ends_the_process_at_once(factory):
    with SinkProcess(factory) as process:
        pass
    assert process._proc.returncode == -signal.SIGKILL  # killed, not waited for: it had nothing to keep


def test_a_factory_that_does_not_import_is_reported_with_its_cause(tmp_path, factory, session, drive):
    broken = tmp_path / "lib" / "broken_factories.py"
    broken.write_text("import no_such_module_here\n", encoding="utf-8")
    with SinkProcess("broken_factories:recorders") as process:
        process.open(folder=tmp_path)
        with pytest.raises(SinkProcessError, match=r"could not import broken_factories(.|\n)*no_such_module_here"):
            drive([process], session)
    assert process._proc.returncode == 1


def test_a_message_that_does_not_unpickle_there_is_reported_and_the_sinks_close(tmp_path, factory, session,
                                                                                 monkeypatch):
    process = SinkProcess(factory)  # its path is fixed now: a module added later is one it cannot import
    late = tmp_path / "late"
    late.mkdir()
    (late / "late_module_here.py").write_text("class Late:\n    pass\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(late))
    import late_module_here
    with process:
        process.open(folder=tmp_path)
        process.begin(late_module_here.Late())
        with pytest.raises(SinkProcessError, match="could not read a message(.|\n)*late_module_here"):
            for record in session.records["open_loop"]:
                process.step(record)
            process.close(session.metrics)
    assert _calls(tmp_path / "second.pkl") == [("close", session.metrics)]


def test_a_failure_in_spare_time_is_reported_once_and_every_sink_closes(tmp_path, factory, session, drive):
    with SinkProcess(factory) as process:
        process.open(folder=tmp_path, fail_idle=True)
        first = iter([True])

        def until_reported():
            """After begin, nothing until the report is in: the process has nothing else to do then (and
            however slowly it starts, it comes to its spare time)."""
            if next(first, False):
                assert process._conn.poll(120), "no report of the failure in spare time"

        with pytest.raises(SinkProcessError, match="spare time went wrong") as failed:
            drive([process], session, between=until_reported)
    assert "queue.Empty" not in str(failed.value)
    assert _calls(tmp_path / "first.pkl")[-1][0] == _calls(tmp_path / "second.pkl")[-1][0] == "close"


def test_a_stop_sent_to_it_does_not_cut_its_files_short(tmp_path, factory, session, drive):
    with SinkProcess(factory) as process:
        process.open(folder=tmp_path)
        process.begin(session.context)
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):  # what a stop of the whole group sends
            os.kill(process._proc.pid, sig)
        time.sleep(0.5)  # long enough for a signal that would end it to have done so
        assert process._proc.poll() is None
        process.close(session.metrics)
    assert _calls(tmp_path / "first.pkl")[-1] == ("close", session.metrics)
    assert process._proc.returncode == 0


def test_leaving_it_open_closes_its_sinks_as_interrupted(tmp_path, factory, session):
    with SinkProcess(factory) as process:
        process.open(folder=tmp_path)
        process.begin(session.context)
    assert _calls(tmp_path / "second.pkl")[-1] == ("close", {"interrupted": True})
    assert process._proc.returncode == 0


def test_ctrl_c_at_the_terminal_does_not_reach_it(factory):
    with SinkProcess(factory) as process:
        # A session of its own: the terminal's signals go to the foreground process group, the run's.
        assert os.getsid(process._proc.pid) == process._proc.pid != os.getsid(0)


def test_a_factory_without_a_function_is_refused():
    with pytest.raises(ValueError, match="expected 'module:function'"):
        SinkProcess("stack.sinks.folder_sinks")
