"""A run directory's tables, or a campaign's table, as pandas or polars DataFrames."""

import csv
import json
import os
from pathlib import Path

# The run directory's tables (crates/analysis/src/run_dir.rs), each as NAME.csv and
# NAME.parquet with its units in NAME.units.csv.
TABLES = ("profiles", "intruder", "global", "profiles_raw")
BACKENDS = ("pandas", "polars")


def _read(path, backend):
    """The table at ``path``: its Parquet beside it where there is one (exact types)."""
    path = Path(path)
    parquet = path.with_suffix(".parquet")
    if backend == "pandas":
        import pandas

        return pandas.read_parquet(parquet) if parquet.exists() else pandas.read_csv(path)
    if backend == "polars":
        import polars

        return polars.read_parquet(parquet) if parquet.exists() else polars.read_csv(path)
    raise ValueError(f"backend {backend!r}: must be one of {', '.join(BACKENDS)}")


def _units(path):
    """``{column: unit}`` from ``NAME.units.csv`` beside ``NAME.csv``; empty without one."""
    units_file = Path(path).with_suffix(".units.csv")
    if not units_file.exists():
        return {}
    with open(units_file, newline="", encoding="utf-8") as f:
        return {row["column"]: row["unit"] for row in csv.DictReader(f)}


class Run:
    """A segforce run directory: its summary, resolved scenario and tables.

    Tables are read when first asked for: ``run.profiles`` (averaged depth profiles with
    their errors), ``run.intruder`` (each intruder's series, F_seg among them),
    ``run.global_`` (the bed's series), ``run.profiles_raw`` (every snapshot's bins), or
    ``run.table(NAME)``. ``run.units[NAME]`` gives each table's units by column.
    """

    def __init__(self, path, backend="pandas"):
        self.path = Path(path)
        if backend not in BACKENDS:
            raise ValueError(f"backend {backend!r}: must be one of {', '.join(BACKENDS)}")
        self.backend = backend
        summary = self.path / "summary.json"
        if not summary.exists():
            raise FileNotFoundError(
                f"{summary}: no summary: {self.path} is not a finished segforce run "
                "(an unfinished one continues with segforce.run(resume=...))"
            )
        with open(summary, encoding="utf-8") as f:
            self.summary = json.load(f)
        self._tables = {}

    @property
    def scenario(self):
        """The resolved scenario, as the run used it (a dict)."""
        return self.summary["scenario"]

    @property
    def units(self):
        return {name: _units(self.path / f"{name}.csv") for name in TABLES}

    def table(self, name):
        if name not in TABLES:
            raise ValueError(f"table {name!r}: a run has {', '.join(TABLES)}")
        if name not in self._tables:
            self._tables[name] = _read(self.path / f"{name}.csv", self.backend)
        return self._tables[name]

    @property
    def profiles(self):
        return self.table("profiles")

    @property
    def intruder(self):
        return self.table("intruder")

    @property
    def global_(self):
        return self.table("global")

    @property
    def profiles_raw(self):
        return self.table("profiles_raw")

    def __repr__(self):
        return f"segforce.Run({os.fspath(self.path)!r})"


def read_run(path, backend="pandas"):
    """The run in directory ``path`` (what ``segforce run -o`` wrote)."""
    return Run(path, backend)


def read_table(path, backend="pandas"):
    """A campaign's table (``results.csv`` of ``segforce campaign collect``, or the campaign
    directory holding it) as a DataFrame, one row per intruder; units in ``.attrs['units']``
    for pandas."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no table (segforce campaign collect writes it)")
    frame = _read(path, backend)
    if backend == "pandas":
        frame.attrs["units"] = _units(path)
    return frame
