"""A finished run's files as Python objects: summary.json, episodes.jsonl and table.md."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pandas is optional (pip install flowbench-harness[pandas])
    import pandas


class Result:
    """One run: ``summary`` (summary.json as a dict), ``episodes`` (episodes.jsonl, one dict per
    episode), ``table_md`` (table.md) and ``run_dir``."""

    def __init__(self, run_dir: str | os.PathLike[str], summary: dict[str, Any], episodes: list[dict[str, Any]], table_md: str):
        self.run_dir = Path(run_dir)
        self.summary = summary
        self.episodes = episodes
        self.table_md = table_md

    @property
    def success_rate(self) -> float:
        """Successes over trials, every task pooled (summary.json's ``overall.rate``)."""
        return self.summary["overall"]["rate"]

    @property
    def successes(self) -> int:
        return self.summary["overall"]["successes"]

    @property
    def trials(self) -> int:
        return self.summary["overall"]["trials"]

    def to_pandas(self) -> pandas.DataFrame:
        """The episodes as a pandas DataFrame, one row per episode (needs pandas)."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from e
        return pandas.DataFrame(self.episodes)

    def __repr__(self) -> str:
        return f"<flowbench.Result {self.successes}/{self.trials} ({self.success_rate:.0%}) in {self.run_dir}>"


def load(run_dir: str | os.PathLike[str]) -> Result:
    """The run in ``run_dir`` (any finished run: the CLI's, a sweep point's, a committed one)."""
    run_dir = Path(run_dir)
    summary_file = run_dir / "summary.json"
    if not summary_file.is_file():
        raise FileNotFoundError(
            f"no summary.json in {run_dir}: not a finished run "
            "(an interrupted one resumes with evaluate(..., out=DIR, resume=True))"
        )
    summary = json.loads(summary_file.read_text())
    episodes_file = run_dir / "episodes.jsonl"
    episodes = []
    if episodes_file.is_file():
        episodes = [json.loads(line) for line in episodes_file.read_text().splitlines() if line.strip()]
    table = run_dir / "table.md"
    return Result(run_dir, summary, episodes, table.read_text() if table.is_file() else "")
