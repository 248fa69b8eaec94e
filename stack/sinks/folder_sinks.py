"""The sinks of a run folder: ``open_loop.csv`` / ``closed_loop.csv``, ``recording.rrd``, ``recording.mcap`` and
``summary.png``, built in whichever process writes them (the run's own, or a sink process beside it)."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Callable

from stack.core.records import Sink
from stack.sinks.csv_sink import CsvSink
from stack.sinks.mcap_sink import ChannelMirror, McapSink
from stack.sinks.rerun_sink import RerunSink, recording_id
from stack.sinks.summary_plot import SummarySink


def folder_sinks(folder: Path, scenario_name: str, seed: int, started: _dt.datetime, title: str,
                 live_urls: tuple[str, ...] = (), notice: Callable[[str], None] = lambda s: None,
                 mirror: ChannelMirror | None = None) -> list[Sink]:
    """Every sink of the run folder ``folder``, its files opened; ``title`` heads summary.png.

    ``live_urls`` are Rerun viewers the recording streams to besides its file, ``mirror`` the Foxglove server
    the MCAP's channels go to as well, ``notice`` where a viewer that went away is reported.
    """
    folder = Path(folder)
    sinks: list[Sink] = [CsvSink(folder)]
    try:
        sinks.append(RerunSink(folder / "recording.rrd", recording_id(scenario_name, seed, started),
                               live_urls=live_urls, notice=notice))
        sinks.append(McapSink(folder / "recording.mcap", mirror=mirror))
    except BaseException:
        for s in sinks:  # the ones already open must still leave valid files
            s.close({"scenario": scenario_name, "seed": seed, "interrupted": True})
        raise
    sinks.append(SummarySink(folder / "summary.png", title))
    return sinks
