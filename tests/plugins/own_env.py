"""A plugin that needs a package flowbench's venv lacks: `tabulate`, which `make own-venv`
installs into `.venv-own` from `tests/plugins/requirements-own-venv.lock` (with numpy, at the
lock's version). It loads only in a Python that has it, named with `--sealed-python`
(tests/e2e/sealed.rs). ``module`` names the package it needs (a test names one nobody has). Its
flow is still: every point stays where it is."""

import importlib
import sys

import numpy as np


class OwnEnv:
    needs_rgb = False

    def __init__(self, module: str = "tabulate"):
        self.package = importlib.import_module(module)
        # Which Python runs it, in the run's log (the child's prints go to its worker's stderr).
        print(f"OwnEnv: {module} {self.package.__version__} in {sys.prefix}", flush=True)

    def predict(
        self, scene: np.ndarray, query: np.ndarray, instruction: str, horizon: int, rng: np.random.Generator
    ) -> np.ndarray:
        return np.repeat(query[:, None, :], horizon + 1, axis=1)
