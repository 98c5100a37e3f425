"""flowbench.evaluate's parts that run no benchmark: its arguments as the binary's flags, the
refusals before a run, the port a resumed run was served at, and the project's model server
answering in this process (the protocol the binary speaks, over a real loopback socket)."""

import base64
import http.client
import io
import json
import os
import stat
import tempfile
import unittest
from pathlib import Path
from unittest import mock

import numpy as np

import flowbench
from flowbench import _run

ROOT = Path(__file__).resolve().parents[2]


class Still:
    """Every query point stays where it is."""

    needs_rgb = False

    def predict(self, scene, query, instruction, horizon, rng):
        return np.repeat(query[:, None, :], horizon + 1, axis=1)


class Batched(Still):
    def predict_batch(self, requests):
        return [self.predict(r.scene, r.query, r.instruction, r.horizon, r.rng) for r in requests]


def wire(x: np.ndarray) -> dict:
    return {"dtype": x.dtype.str, "shape": list(x.shape), "data": base64.b64encode(x.tobytes()).decode("ascii")}


class Flags(unittest.TestCase):
    def test_the_arguments_given_become_flags_and_sets_are_json_unless_text(self):
        sets = {"policy.beta": 1, "run.name": "x", "flow.k": {"a": [1]}}
        flags = _run.run_flags("safe-open", 2, None, 0, None, "my.yaml", sets)
        self.assertEqual(
            flags,
            ["--tasks", "safe-open", "--trials", "2", "--seed", "0", "--config", "my.yaml"]
            + ["--set", "policy.beta=1", "--set", "run.name=x", "--set", 'flow.k={"a": [1]}'],
        )
        flags = _run.run_flags(["a", "b"], None, "sapien", None, 2, None, None)
        self.assertEqual(flags, ["--tasks", "a,b", "--backend", "sapien", "--jobs", "2"])

    def test_the_default_folder_names_the_backend_and_a_safe_model_name(self):
        out = _run.default_out(None, "my model/v1: " + "x" * 80)
        self.assertEqual(out.parent, Path("results") / "runs")
        stamp, backend, name = out.name.split("-", 2)
        self.assertEqual((len(stamp), backend), (len("20261224T120000Z"), "default"))
        self.assertEqual(name, ("my_model_v1__" + "x" * 80)[:60])

    def test_a_resumed_run_is_served_at_its_recorded_port_and_only_an_evaluate_run_resumes(self):
        with tempfile.TemporaryDirectory() as tmp:
            config = Path(tmp) / "config.json"
            config.write_text(json.dumps({"run": {"model": "server:http://127.0.0.1:8123/"}}))
            self.assertEqual(_run.recorded_port(Path(tmp)), 8123)
            config.write_text(json.dumps({"run": {"model": "oracle"}}))
            with self.assertRaisesRegex(ValueError, r"not a run of flowbench\.evaluate .*'oracle'.*flowbench run --resume"):
                _run.recorded_port(Path(tmp))


class Refusals(unittest.TestCase):
    def test_a_model_without_predict_is_refused_before_the_binary_is_looked_for(self):
        with mock.patch.dict(os.environ, {"FLOWBENCH_BIN": "/nonexistent/flowbench"}):
            with self.assertRaisesRegex(TypeError, "object has no predict"):
                flowbench.evaluate(object())

    def test_the_binary_named_must_be_executable(self):
        with tempfile.TemporaryDirectory() as tmp:
            binary = Path(tmp) / "flowbench"
            binary.write_text("#!/bin/sh\n")
            with mock.patch.dict(os.environ, {"FLOWBENCH_BIN": str(binary)}):
                with self.assertRaisesRegex(FileNotFoundError, "is not an executable file"):
                    flowbench.find_binary()
                binary.chmod(binary.stat().st_mode | stat.S_IXUSR)
                self.assertEqual(flowbench.find_binary(), str(binary))

    def test_a_bad_window_or_batch_size_is_refused_naming_the_argument(self):
        with self.assertRaisesRegex(ValueError, "batch_window_ms must be a number of milliseconds >= 0, not -1"):
            _run.model_calls(ROOT, Batched(), True, -1, None)
        with self.assertRaisesRegex(ValueError, "max_batch must be a whole number >= 1, not 0"):
            _run.model_calls(ROOT, Batched(), True, None, 0)

    def test_a_model_with_predict_batch_is_batched_unless_told_not_to(self):
        cases = ((Batched(), True, "batched"), (Batched(), False, "one request"), (Still(), True, "one request"))
        for model, batch, mode in cases:
            calls = _run.model_calls(ROOT, model, batch, None, None)
            try:
                self.assertIn(mode, calls.mode())
            finally:
                calls.close()


class Served(unittest.TestCase):
    def test_the_model_is_served_on_loopback_with_the_project_s_protocol(self):
        model = Batched()
        with _run.Served(model, "Batched", ROOT, _run.model_calls(ROOT, model, True, None, None)) as served:
            host, port = served.url.removeprefix("http://").split(":")
            self.assertEqual(host, "127.0.0.1")
            conn = http.client.HTTPConnection(host, int(port), timeout=30)
            conn.request("GET", "/v2/info")
            info = json.loads(conn.getresponse().read())
            expected = {"protocol": "flowbench-flow", "version": 2, "model": "Batched", "needs_rgb": False, "wants": []}
            self.assertEqual(info, expected)
            query = np.array([[0.0, 0.0, 0.8], [0.01, 0.0, 0.8]])
            scene = np.zeros((4, 6), dtype=np.float32)
            body = {"version": 2, "scene": wire(scene), "query": wire(query), "instruction": "open Safe", "horizon": 3, "seed": 7}
            conn.request("POST", "/v2/predict", json.dumps(body), {"Content-Type": "application/json"})
            reply = json.loads(conn.getresponse().read())["flow"]
            conn.close()
        flow = np.frombuffer(base64.b64decode(reply["data"]), dtype=reply["dtype"]).reshape(reply["shape"])
        np.testing.assert_array_equal(flow, np.repeat(query[:, None, :], 4, axis=1))


class Relay(unittest.TestCase):
    def test_the_binary_s_lines_are_passed_on_and_the_last_twenty_kept(self):
        lines = [f"line {i}\n" for i in range(25)]
        sink, keep = io.StringIO(), []
        _run.relay(iter(lines), sink, keep)
        self.assertEqual((sink.getvalue(), keep), ("".join(lines), lines[-20:]))


if __name__ == "__main__":
    unittest.main()
