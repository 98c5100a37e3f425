"""The data-scale report reads a sweep, its trainings and its offline scores, and says which file
is missing when one is."""

import csv
import json
import os
import tempfile
import unittest

from scaleflow import data_scale

TASKS = ("safe-open", "drawer-close")


def make_study(root, points):
    """A study folder as `make data-scale` leaves it: ``points`` is (label, clips, successes, ade)."""
    out = os.path.join(root, "results", "data-scale")
    rows = []
    for label, clips, successes, ade in points:
        weights = f"weights/{label}/weights.npz"
        os.makedirs(os.path.join(root, os.path.dirname(weights)))
        with open(os.path.join(root, os.path.dirname(weights), "train.json"), "w") as f:
            json.dump({"train_clips": clips, "steps": 100, "best_step": 90, "best_val_ade_cm": ade + 0.1}, f)
        os.makedirs(os.path.join(out, label))
        with open(os.path.join(out, label, "config.json"), "w") as f:
            json.dump({"run": {"model": f"baseline:{weights}"}}, f)
        os.makedirs(os.path.join(out, "scores", label))
        with open(os.path.join(out, "scores", label, "score.json"), "w") as f:
            json.dump({"overall": {"clips": 36, "ade_cm": {"mean": ade, "ci_low": ade - 0.05, "ci_high": ade + 0.05}}}, f)
        row = {"point": label, "variant": label, "trials": 20, "successes": successes, "rate": successes / 20}
        row.update(ci_low=0.1, ci_high=0.9, ade_cm=1.0)
        for t in TASKS:
            row[f"{t}_successes"], row[f"{t}_trials"] = successes // 2, 10
        row["verdict"], row["p"] = ("", "") if clips == max(c for _, c, _, _ in points) else ("worse", "0.01")
        rows.append(row)
    with open(os.path.join(out, "sweep.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return out


class DataScaleReport(unittest.TestCase):
    def test_points_are_ordered_by_clips_and_carry_each_source(self):
        with tempfile.TemporaryDirectory() as root:
            out = make_study(root, [("clips=400", 400, 16, 0.5), ("clips=25", 25, 4, 1.5), ("clips=100", 100, 9, 0.9)])
            points = data_scale.write(out, root)
            self.assertEqual([p["clips"] for p in points], [25, 100, 400])
            self.assertEqual([p["successes"] for p in points], [4, 9, 16])
            self.assertAlmostEqual(points[0]["test_ade_cm"][0], 1.5)
            self.assertAlmostEqual(points[0]["val_ade_cm"], 1.6)
            self.assertEqual(points[1]["openings"]["safe-open"], (4, 10))
            md = open(os.path.join(out, "data-scale.md")).read()
            self.assertIn("**16/20** (80%)", md)
            self.assertIn("worse, p = 0.01", md)
            self.assertLess(md.index("| 25 |"), md.index("| 400 |"))
            svg = open(os.path.join(out, "data-scale.svg")).read()
            self.assertEqual(svg.count("<circle"), 6)  # three points in each of two panels

    def test_a_missing_score_is_named(self):
        with tempfile.TemporaryDirectory() as root:
            out = make_study(root, [("clips=25", 25, 4, 1.5), ("clips=100", 100, 9, 0.9)])
            os.remove(os.path.join(out, "scores", "clips=25", "score.json"))
            with self.assertRaises(data_scale.ReportError) as e:
                data_scale.write(out, root)
            self.assertIn(os.path.join("scores", "clips=25", "score.json"), str(e.exception))

    def test_a_point_that_is_not_the_baseline_is_refused(self):
        with tempfile.TemporaryDirectory() as root:
            out = make_study(root, [("clips=25", 25, 4, 1.5)])
            with open(os.path.join(out, "clips=25", "config.json"), "w") as f:
                json.dump({"run": {"model": "oracle"}}, f)
            with self.assertRaisesRegex(data_scale.ReportError, "not baseline:PATH"):
                data_scale.write(out, root)


if __name__ == "__main__":
    unittest.main()
