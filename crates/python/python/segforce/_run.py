"""Running a scenario from Python, with progress, as ``segforce run`` does."""

import json
import os
import sys
import time
from pathlib import Path

from . import _native
from ._tables import Run


class _Bar:
    """tqdm's bar where tqdm is installed, else a line on stderr every few seconds."""

    def __init__(self):
        try:
            from tqdm import tqdm
        except ImportError:
            tqdm = None
        self._tqdm = tqdm(unit="step", dynamic_ncols=True) if tqdm else None
        self._last = 0.0

    def __call__(self, step, end_step, time_s, phase):
        if self._tqdm is not None:
            self._tqdm.total = end_step
            self._tqdm.n = step
            self._tqdm.set_postfix_str(f"{phase} t = {time_s:.3f} s", refresh=False)
            self._tqdm.refresh()
        elif time.monotonic() - self._last >= 5.0:
            self._last = time.monotonic()
            print(f"segforce: {phase} t = {time_s:.3f} s, step {step} of {end_step}", file=sys.stderr)

    def close(self):
        if self._tqdm is not None:
            self._tqdm.close()


def run(scenario=None, output=None, *, resume=None, quick=False, threads=None, progress=True):
    """Runs a scenario and returns its :class:`Run`.

    ``scenario``: a dict with the keys of a scenario file (``{"version": 1, "flow": {...}}``)
    or the path of a TOML scenario file; ``output``: a new (or empty) run directory. Or
    ``resume``: a run directory to continue from its last checkpoint. ``quick`` is the
    small smoke run of ``segforce run --quick``; ``threads`` the worker threads [default:
    the scenario's, else every core]. ``progress``: True for a bar (tqdm where installed),
    False for none, or a callable ``f(step, end_step, time, phase)``.

    Ctrl-C writes a checkpoint and raises KeyboardInterrupt; ``run(resume=DIR)`` goes on.
    A bad scenario raises ValueError naming the key and why; a run that fails, RuntimeError.
    """
    if resume is not None:
        if scenario is not None or output is not None:
            raise ValueError("resume continues a run: give it alone, without scenario or output")
        text, is_json = None, False
    elif output is None:
        raise ValueError("output: the run directory to write is needed")
    elif isinstance(scenario, dict):
        text, is_json = json.dumps(scenario), True
    elif isinstance(scenario, (str, os.PathLike)):
        text, is_json = Path(scenario).read_text(encoding="utf-8"), False
    else:
        raise ValueError("scenario: a dict of the scenario's keys, or a scenario file's path")
    bar = _Bar() if progress is True else None
    callback = bar if bar is not None else (progress or None)
    try:
        directory, finished = _native.run(
            text,
            json=is_json,
            output=None if output is None else os.fspath(output),
            resume=None if resume is None else os.fspath(resume),
            quick=quick,
            threads=threads,
            progress=callback,
        )
    finally:
        if bar is not None:
            bar.close()
    if not finished:
        raise RuntimeError(f"{directory}: stopped before its end; run(resume=...) continues it")
    return Run(directory)
