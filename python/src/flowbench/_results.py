"""A finished run's files as Python objects: summary.json, episodes.jsonl and table.md."""

import json
from pathlib import Path


class Result:
    """One run: ``summary`` (summary.json as a dict), ``episodes`` (episodes.jsonl, one dict per
    episode), ``table_md`` (table.md) and ``run_dir``."""

    def __init__(self, run_dir, summary, episodes, table_md):
        self.run_dir = Path(run_dir)
        self.summary = summary
        self.episodes = episodes
        self.table_md = table_md

    @property
    def success_rate(self):
        """Successes over trials, every task pooled (summary.json's ``overall.rate``)."""
        return self.summary["overall"]["rate"]

    @property
    def successes(self):
        return self.summary["overall"]["successes"]

    @property
    def trials(self):
        return self.summary["overall"]["trials"]

    def to_pandas(self):
        """The episodes as a pandas DataFrame, one row per episode (needs pandas)."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from e
        return pandas.DataFrame(self.episodes)

    def __repr__(self):
        return f"<flowbench.Result {self.successes}/{self.trials} ({self.success_rate:.0%}) in {self.run_dir}>"


def load(run_dir):
    """The run in ``run_dir`` (any finished run: the CLI's, a sweep point's, a committed one)."""
    run_dir = Path(run_dir)
    summary_file = run_dir / "summary.json"
    if not summary_file.is_file():
        raise FileNotFoundError(f"no summary.json in {run_dir}: not a finished run (an interrupted one resumes with evaluate(..., out=DIR, resume=True))")
    summary = json.loads(summary_file.read_text())
    episodes_file = run_dir / "episodes.jsonl"
    episodes = [json.loads(line) for line in episodes_file.read_text().splitlines() if line.strip()] if episodes_file.is_file() else []
    table = run_dir / "table.md"
    return Result(run_dir, summary, episodes, table.read_text() if table.is_file() else "")
