"""flowbench from Python: score a model object you hold (a notebook's GPU model works unchanged).

    import flowbench
    res = flowbench.evaluate(MyModel(), tasks=["safe-open"], trials=10, backend="mujoco")
    res.success_rate, res.table_md, res.episodes, res.to_pandas()
    flowbench.load("results/runs/...")
    obs = flowbench.observe("safe-open", 0, backend="mujoco")   # a model's first call, to debug
    obs.scene, obs.query, obs.context, obs.oracle_flow, obs.predict(MyModel())

``evaluate`` serves the model from this process (flowbench's HTTP protocol, the project's own
``policies/serve.py``, on a loopback port, in a thread) and runs the flowbench binary against it.
``observe`` runs one episode up to its first model call and returns what the model is handed
there, with the oracle's flow. Only numpy is needed. docs/python.md has the details.
"""

from ._observe import Observation, ObserveError, observe
from ._results import Result, load
from ._run import RunError, evaluate, find_binary

__all__ = ["evaluate", "load", "observe", "Observation", "ObserveError", "Result", "RunError", "find_binary"]
__version__ = "0.1.0"
