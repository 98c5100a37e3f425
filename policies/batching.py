"""How a served model is called by the threads that answer the workers' requests
(``policies/serve.py``, ``flowbench.evaluate``): one request at a time (``Serial``), or, for a
plugin with ``predict_batch``, the pending requests together (``Batcher``).

The batcher's one thread calls the model. When a request is pending it waits until the first
pending request is ``window_ms`` old (or ``max_batch`` are pending), then hands all that are
pending (at most ``max_batch``) to one ``predict_batch`` call. Requests that arrived while the
model was busy are already that old, so under load nothing waits; the window only gathers the
workers' requests that arrive close together while the model is idle. A worker has at most one
request outstanding, so a call holds at most as many requests as there are workers.

Only the standard library and ``flowbench_plugin``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import flowbench_plugin

if TYPE_CHECKING:
    import numpy as np

    from flowbench_plugin import Plugin, Request

# Long enough to catch requests of workers stepping together (a policy step's simulation is tens
# of milliseconds or more), short beside a model call worth batching; docs/models.md.
WINDOW_MS = 5.0


def check_options(window_ms: float, max_batch: int | None, what: Sequence[str] = ("batch_window_ms", "max_batch")) -> None:
    """Refuses a window that is not a finite number of milliseconds >= 0, or a ``max_batch`` that
    is not a whole number >= 1 (None: no limit); ``what`` names the two options in the error."""
    if isinstance(window_ms, bool) or not isinstance(window_ms, (int, float)) or not math.isfinite(window_ms) or window_ms < 0:
        raise ValueError(f"{what[0]} must be a number of milliseconds >= 0, not {window_ms!r}")
    if max_batch is not None and (isinstance(max_batch, bool) or not isinstance(max_batch, int) or max_batch < 1):
        raise ValueError(f"{what[1]} must be a whole number >= 1, not {max_batch!r} (leave it out for no limit)")


class Serial:
    """``predict`` on one request at a time, in the caller's thread (the model need not be
    thread-safe)."""

    def __init__(self, model: Plugin):
        self.model = model
        self._lock = threading.Lock()

    def predict(self, req: Request) -> np.ndarray:
        with self._lock:
            return flowbench_plugin.call(self.model, req)

    def mode(self) -> str:
        return "one request at a time (predict)"

    def close(self) -> None:
        pass


class Slot:
    """Where the batcher leaves one request's outcome for the thread waiting on it."""

    def __init__(self, req: Request):
        self.req: Request = req
        self.outcome: np.ndarray | BaseException | None = None
        self.done = threading.Event()


class Batcher:
    """``predict_batch`` on the pending requests, from one thread of its own (module docstring)."""

    def __init__(self, model: Plugin, window_ms: float = WINDOW_MS, max_batch: int | None = None):
        check_options(window_ms, max_batch)
        self.model, self.window, self.max_batch = model, window_ms / 1000.0, max_batch or math.inf
        self._pending: list[tuple[float, Slot]] = []  # (arrival time, Slot), oldest first
        self._cond = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._serve, name="flowbench-batcher", daemon=True)
        self._thread.start()

    def predict(self, req: Request) -> np.ndarray:
        """The answer to ``req``, once a ``predict_batch`` call has given it; raises its failure."""
        slot = Slot(req)
        with self._cond:
            if self._closed:
                raise RuntimeError("the model server is shutting down")
            self._pending.append((time.monotonic(), slot))
            self._cond.notify()
        slot.done.wait()
        if isinstance(slot.outcome, BaseException):
            raise slot.outcome
        return slot.outcome

    def mode(self) -> str:
        most = "any number" if self.max_batch == math.inf else f"at most {self.max_batch}"
        return f"pending requests batched into predict_batch (window {self.window * 1000:g} ms, {most} per call)"

    def close(self) -> None:
        """Lets the batcher's thread end once the requests already pending are answered, so a
        finished ``evaluate`` leaves no thread holding the model. Not waited for: a model still
        in a call (a hung one, after Ctrl-C) must not hold up the caller."""
        with self._cond:
            self._closed = True
            self._cond.notify()

    def _take(self) -> list[Slot]:
        """The next call's slots: waits for a request, then for the window or a full batch. Empty
        once closed with nothing pending."""
        with self._cond:
            while not self._pending and not self._closed:
                self._cond.wait()
            while self._pending and len(self._pending) < self.max_batch and not self._closed:
                left = self._pending[0][0] + self.window - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            n = min(len(self._pending), self.max_batch)
            taken, self._pending = self._pending[:n], self._pending[n:]
        return [slot for _, slot in taken]

    def _serve(self) -> None:
        while True:
            slots = self._take()
            if not slots:
                return
            outcomes = flowbench_plugin.predict_batch(self.model, [s.req for s in slots])
            for slot, outcome in zip(slots, outcomes):
                slot.outcome = outcome
                slot.done.set()


def caller(model: Plugin, batch: bool = True, window_ms: float = WINDOW_MS, max_batch: int | None = None) -> Serial | Batcher:
    """A ``Batcher`` for a plugin with ``predict_batch`` (unless ``batch`` is False), else
    ``Serial``."""
    check_options(window_ms, max_batch)
    if batch and flowbench_plugin.batched(model):
        return Batcher(model, window_ms, max_batch)
    return Serial(model)
