"""flowbench.load: a finished run's files as a Result, on the committed ci-gate baseline and on
folders that lack some of them."""

import json
import shutil
import tempfile
import unittest
from pathlib import Path

import flowbench

ROOT = Path(__file__).resolve().parents[2]
BASELINE = ROOT / "results" / "baselines" / "ci-gate"


class Load(unittest.TestCase):
    def test_a_committed_run_reads_as_its_files_say(self):
        run = flowbench.load(str(BASELINE))
        summary = json.loads((BASELINE / "summary.json").read_text())
        self.assertEqual(run.run_dir, BASELINE)
        self.assertEqual(run.summary, summary)
        self.assertEqual((run.successes, run.trials, run.success_rate), (12, 12, 1.0))
        self.assertEqual(len(run.episodes), len((BASELINE / "episodes.jsonl").read_text().splitlines()))
        self.assertEqual({e["task"] for e in run.episodes}, {t["task"] for t in summary["tasks"]})
        self.assertEqual(run.table_md, (BASELINE / "table.md").read_text())
        self.assertEqual(repr(run), f"<flowbench.Result 12/12 (100%) in {BASELINE}>")

    def test_a_folder_without_a_summary_is_not_a_finished_run(self):
        with tempfile.TemporaryDirectory() as tmp:
            with self.assertRaisesRegex(FileNotFoundError, r"no summary\.json in .*resume=True"):
                flowbench.load(tmp)

    def test_a_summary_alone_has_no_episodes_and_no_table(self):
        with tempfile.TemporaryDirectory() as tmp:
            shutil.copy(BASELINE / "summary.json", tmp)
            run = flowbench.load(Path(tmp))
            self.assertEqual((run.episodes, run.table_md), ([], ""))
            # Blank lines are no episodes.
            (Path(tmp) / "episodes.jsonl").write_text('{"task": "safe-open"}\n\n')
            self.assertEqual(flowbench.load(tmp).episodes, [{"task": "safe-open"}])


if __name__ == "__main__":
    unittest.main()
