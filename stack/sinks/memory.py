"""A sink that keeps everything in memory, for tests and for callers that want the records."""

from __future__ import annotations

from stack.core.records import RunContext, RunResult, StepRecord


class MemorySink:
    """Collects the context, every record, every result and the final metrics."""

    def __init__(self):
        self.context: RunContext | None = None
        self.records: list[StepRecord] = []
        self.results: dict[str, RunResult] = {}
        self.run_metrics: dict[str, dict] = {}
        self.final_metrics: dict | None = None
        self.closed = 0

    def begin(self, context: RunContext) -> None:
        self.context = context

    def step(self, record: StepRecord) -> None:
        self.records.append(record)

    def end_run(self, result: RunResult, metrics: dict) -> None:
        self.results[result.run] = result
        self.run_metrics[result.run] = metrics

    def close(self, metrics: dict) -> None:
        self.final_metrics = metrics
        self.closed += 1
