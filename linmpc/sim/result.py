"""A closed-loop run (:class:`SimResult`): its record, and the result JSON and summary its
metrics give (:mod:`linmpc.sim.metrics`), which read the record and never the run."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from linmpc.io import write_json
from linmpc.sim.metrics import result, summary
from linmpc.sim.record import RunRecord


@dataclass
class SimResult(RunRecord):
    """A closed-loop run: its :class:`~linmpc.sim.record.RunRecord` (the plant's states, the
    inputs applied, the controller's records and what the run found) and its report."""

    def result(self) -> dict[str, Any]:
        """The run's result JSON object (see :doc:`/result-json`)."""
        return result(self)

    def summary(self) -> str:
        """A few lines about the run: outcome, safety, tracking, energy, step times."""
        return summary(self.result())

    def to_json(self, path: str | Path | None = None) -> dict[str, Any]:
        """The result JSON object; with ``path``, also written there atomically.

        Parameters
        ----------
        path : str or Path, optional
            Where to write it.
        """
        res = self.result()
        if path is not None:
            write_json(path, res)
        return res
