#!/usr/bin/env python3
"""Unit checks of the statistics scripts that the tracker's decisions rest on:
eval-stats.py's bootstrap within clips, cross-validate.py's choice and rule,
and crowd-summary.py's mean and spread over replicates."""
import io
import json
import os
import sys
import tempfile
import unittest
from contextlib import redirect_stdout
from importlib import import_module

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
stats = import_module("eval-stats")
cv = import_module("cross-validate")
crowd = import_module("crowd-summary")


class BootstrapWithinClips(unittest.TestCase):
    def test_two_equal_sides_give_zero_inside_the_interval(self):
        pairs = [([0.5, 0.6, 0.7], [0.5, 0.6, 0.7]) for _ in range(10)]
        mean, lo, hi = stats.bootstrap_within(pairs, reps=500)
        self.assertAlmostEqual(mean, 0.0)
        self.assertLessEqual(lo, 0.0)
        self.assertGreaterEqual(hi, 0.0)

    def test_a_shift_larger_than_the_seed_noise_is_found(self):
        pairs = [([0.50, 0.52, 0.48], [0.60, 0.62, 0.58]) for _ in range(10)]
        mean, lo, hi = stats.bootstrap_within(pairs, reps=500)
        self.assertAlmostEqual(mean, 0.1)
        self.assertGreater(lo, 0.0)

    def test_seed_noise_widens_the_interval_beyond_the_clips_alone(self):
        # The per-clip means differ by 0.01 everywhere, but each mean is of two
        # seeds 0.2 apart: within clips the difference is not significant.
        pairs = [([0.4, 0.6], [0.41, 0.61]) for _ in range(10)]
        _, lo_clips, _ = stats.bootstrap([0.01] * 10, reps=500)
        _, lo_within, _ = stats.bootstrap_within(pairs, reps=500)
        self.assertGreater(lo_clips, 0.0)
        self.assertLess(lo_within, 0.0)


class CrossValidationRule(unittest.TestCase):
    def row(self, chosen, gain_ci, tracking_gain=0.0, tracking_ci=(0.0, 0.0)):
        return {"chosen_all": chosen, "cv_gain_ci90": list(gain_ci),
                "tracking_gain": tracking_gain, "tracking_gain_ci90": list(tracking_ci)}

    def test_a_tracking_gain_outside_noise_keeps_the_tracking_choice(self):
        self.assertEqual(cv.decide(self.row("b", (0.01, 0.02)), self.row("c", (0.1, 0.2)), "a"), "b")

    def test_a_prediction_choice_that_loses_tracking_is_refused(self):
        # The tracking choices keep the reference (gain 0); the value chosen for
        # its prediction loses tracking where it is chosen: the reference stays.
        track = self.row("a", (0.0, 0.0))
        predict = self.row("c", (0.1, 0.3), tracking_gain=-0.02, tracking_ci=(-0.04, -0.004))
        self.assertEqual(cv.decide(track, predict, "a"), "a")

    def test_a_prediction_choice_that_keeps_tracking_stays(self):
        track = self.row("a", (-0.01, 0.01))
        predict = self.row("c", (0.1, 0.3), tracking_gain=0.002, tracking_ci=(-0.01, 0.015))
        self.assertEqual(cv.decide(track, predict, "a"), "c")

    def test_prediction_within_noise_gives_the_reference(self):
        self.assertEqual(cv.decide(self.row("a", (0, 0)), self.row("c", (-0.01, 0.2)), "a"), "a")

    def test_the_best_value_leaves_the_held_out_clip_out_and_ties_go_to_the_reference(self):
        score = {"a": {"x": 0.5, "y": 0.5, "z": 0.9}, "b": {"x": 0.6, "y": 0.6, "z": 0.1}}
        clips = ["x", "y", "z"]
        self.assertEqual(cv.best_value(score, clips, ["a", "b"], "a", "z"), "b")
        self.assertEqual(cv.best_value(score, clips, ["a", "b"], "a", "x"), "a")
        tie = {"a": {"x": 0.5}, "b": {"x": 0.5}}
        self.assertEqual(cv.best_value(tie, ["x"], ["a", "b"], "a", None), "a")


class CrowdSummary(unittest.TestCase):
    def test_mean_and_spread_of_the_whole_clip_over_replicates(self):
        with tempfile.TemporaryDirectory() as d:
            for k, (acc, swaps) in enumerate([(0.6, 100), (0.7, 110)]):
                run = {"variants": {"full": {"sequences": {
                    "clip": {"accuracy": acc, "eao": 0.2, "failures": 10 + k, "id_swaps": swaps},
                    "clip/id1": {"accuracy": 0.0, "eao": 0.0, "failures": 99, "id_swaps": 0}}}}}
                json.dump(run, open(os.path.join(d, f"r-{k}.json"), "w"))
            out = io.StringIO()
            sys.argv = ["crowd-summary.py", f"x={d}/r-*.json"]
            with redirect_stdout(out):
                crowd.main()
        row = out.getvalue().splitlines()[-1]
        self.assertEqual(row, "| x | 2 | 0.650 ± 0.071 | 0.200 ± 0.000 | 10.5 ± 0.7 | 105.0 ± 7.1 |")


if __name__ == "__main__":
    unittest.main()
