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
    """The table at ``path`` (its Parquet beside it where there is one: exact types), with
    its units by column in ``frame.attrs["units"]`` in either backend."""
    path = Path(path)
    parquet = path.with_suffix(".parquet")
    if backend == "pandas":
        import pandas

        frame = pandas.read_parquet(parquet) if parquet.exists() else pandas.read_csv(path)
        frame.attrs["units"] = _units(path)
    elif backend == "polars":
        import polars

        frame = polars.read_parquet(parquet) if parquet.exists() else polars.read_csv(path)
        # polars frames have no metadata of their own; this attribute is the same place as
        # pandas' and stays with this frame (not with frames derived from it).
        frame.attrs = {"units": _units(path)}
    else:
        raise ValueError(f"backend {backend!r}: must be one of {', '.join(BACKENDS)}")
    return frame


def _units(path):
    """``{column: unit}`` from ``NAME.units.csv`` beside ``NAME.csv``; empty without one."""
    units_file = Path(path).with_suffix(".units.csv")
    if not units_file.exists():
        return {}
    with open(units_file, newline="", encoding="utf-8") as f:
        return {row["column"]: row["unit"] for row in csv.DictReader(f)}


class Run:
    """A finished segforce run directory: its summary, resolved scenario and tables.

    Tables are read when first asked for, as pandas (default) or polars DataFrames with SI
    units (m, kg, s, N, Pa), z measured up from the bottom wall's surface:
    ``run.profiles`` (averaged depth profiles with their standard errors), ``run.intruder``
    (each intruder's series: F_seg in ``segregation_force`` [N] among them), ``run.global_``
    (the bed's series), ``run.profiles_raw`` (every snapshot's bins), or
    ``run.table(NAME)``. Each frame's units by column are in ``frame.attrs["units"]``, and
    all of them in ``run.units``. ``run.summary`` is ``summary.json`` as a dict: F_seg of
    each intruder with its standard error [N], the local flow there and the law's prediction.

    >>> run = segforce.read_run(finished_run)
    >>> run.summary["schema"]
    'segforce-summary'
    >>> run.profiles.attrs["units"]["shear_rate"]
    '1/s'
    """

    def __init__(self, path, backend="pandas"):
        self.path = Path(path)
        if backend not in BACKENDS:
            raise ValueError(f"backend {backend!r}: must be one of {', '.join(BACKENDS)}")
        self.backend = backend
        from . import _native

        summary = _native.read_summary(os.fspath(self.path))
        if summary is None:
            raise FileNotFoundError(
                f"{self.path}: no summary.json or run_info.json: not a finished segforce run "
                "(an unfinished one continues with segforce.run(resume=...))"
            )
        self.summary = json.loads(summary)
        self._tables = {}

    @property
    def scenario(self):
        """The resolved scenario, as the run used it (a dict of the scenario file's keys)."""
        return self.summary["scenario"]

    @property
    def units(self):
        """``{table: {column: unit}}`` for every table of the run, from ``NAME.units.csv``
        (SI; an empty string for a dimensionless column).

        >>> segforce.read_run(finished_run).units["intruder"]["segregation_force"]
        'N'
        """
        return {name: _units(self.path / f"{name}.csv") for name in TABLES}

    def table(self, name):
        """The table ``name`` (one of ``profiles``, ``intruder``, ``global``,
        ``profiles_raw``) as a DataFrame of this run's backend, units in
        ``.attrs["units"]``; read once, then kept."""
        if name not in TABLES:
            raise ValueError(f"table {name!r}: a run has {', '.join(TABLES)}")
        if name not in self._tables:
            self._tables[name] = _read(self.path / f"{name}.csv", self.backend)
        return self._tables[name]

    @property
    def profiles(self):
        """Depth profiles averaged over the run's window, one row per bin: ``z`` [m], packing
        fraction, velocity [m/s], shear rate [1/s], pressure [Pa], their gradients, local μ
        and I, each with its ``_stderr``."""
        return self.table("profiles")

    @property
    def intruder(self):
        """Each intruder's series, one row per sample: ``time`` [s], its height ``z`` [m],
        the tether's ``spring_force`` and the bed's ``contact_force_x/y/z`` on it [N], and
        F_seg ``segregation_force`` [N] (NaN before it is tethered)."""
        return self.table("intruder")

    @property
    def global_(self):
        """The bed's series, one row per sample: ``time`` [s], ``kinetic_energy`` [J], the
        walls' pressures [Pa] and the lid's height ``top_wall_height`` [m]."""
        return self.table("global")

    @property
    def profiles_raw(self):
        """Every snapshot's depth bins, unaveraged: time [s], ``z`` [m] and the profiles'
        quantities, for averaging windows of one's own."""
        return self.table("profiles_raw")

    def __repr__(self):
        return f"segforce.Run({os.fspath(self.path)!r})"


def read_run(path, backend="pandas"):
    """The finished run in directory ``path`` (what ``segforce run -o`` or
    :func:`segforce.run` wrote) as a :class:`Run`; ``backend``: "pandas" or "polars"."""
    return Run(path, backend)


def read_table(path, backend="pandas"):
    """A campaign's table (``results.csv`` of ``segforce campaign collect``, or the campaign
    directory holding it) as a DataFrame, one row per intruder of each case, the case's
    name in ``case``; units by column (SI) in ``.attrs["units"]`` in either backend."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no table (segforce campaign collect writes it)")
    return _read(path, backend)


def fit(path):
    """The paper's fits of a campaign's table (``results.csv`` of ``segforce campaign
    collect``, or the campaign directory holding it), the same functions and numbers as
    ``segforce fit`` writes to ``fits.json``, as a dict.

    ``fits["size_ratios"]`` holds, per size ratio R: ``kinematic`` (f_k, the slope of F_seg
    against (p/γ̇)(∂γ̇/∂z)V_i through the origin at g_z = 0, fig. 4b) and ``gravity`` (f_g,
    the slope of F_seg − f_k F_k against −(∂p/∂z)V_i, fig. 5b), each with ``slope``,
    ``stderr`` (the fit's), ``stderr_from_scatter``, ``reduced_chi_squared`` and
    ``points``; both together in ``combined``. ``fits["f_g_form"]`` and ``fits["f_k_form"]``
    are eqs. (3.4)–(3.5) fitted across R where at least five size ratios are measured.
    """
    from . import _native

    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no table (segforce campaign collect writes it)")
    return json.loads(_native.fit(os.fspath(path)))


def plot(path, output=None, formats=("png", "svg")):
    """The paper's figures of a finished run directory (its depth profiles, F_seg(t)) or of
    a campaign's table (``results.csv``, or the campaign directory: figs. 4-8, 10, μ(I)),
    drawn by the same functions as ``segforce plot``, into ``output`` (default:
    ``figures/`` beside them) in each of ``formats``; returns the paths written.

    >>> paths = segforce.plot(finished_run, "figs", formats=["png"])
    >>> "figs/profiles.png" in paths
    True
    """
    from . import _native

    path = Path(path)
    run = _native.read_summary(os.fspath(path)) is not None if path.is_dir() else False
    table = path / "results.csv" if path.is_dir() and not run else path
    if not run and not table.exists():
        raise FileNotFoundError(
            f"{path}: neither a run directory nor a campaign's table (segforce campaign collect "
            "writes it)")
    home = path if path.is_dir() else path.parent
    output = Path(output) if output is not None else home / "figures"
    return _native.figures(os.fspath(path if run else table), os.fspath(output),
                           list(formats), run)


def validate(root=".", output=None, quick=False):
    """The validation report of the segforce repository at ``root`` from the cases of its
    validation campaigns finished so far, written and computed by the same functions as
    ``segforce validate --report-only``: ``results.json``, ``VALIDATION.md`` and the
    figures go into ``output`` (default: the repository's ``validation/`` and its
    ``VALIDATION.md``); returns ``results.json`` as a dict. Each entry of
    ``results["entries"]`` (``f_k_R2``, ``f_g_R2``, ``chute_crossover_R``, ...) holds
    ``value`` and ``stderr``, ``paper`` (only what the paper reports) and ``law``. The
    cases themselves run with ``segforce validate`` or ``segforce campaign run``."""
    from . import _native

    return json.loads(_native.validate(os.fspath(root),
                                       None if output is None else os.fspath(output), quick))
