"""segforce from Python: the segregation-force scaling law of Jing et al. (J. Fluid Mech.
2021) on NumPy arrays, segforce's run directories and campaign tables as DataFrames, and
runs of a scenario.

    >>> import segforce
    >>> segforce.f_g([1.5, 2.0, 3.0]).round(3)            # eq. (3.4)
    array([2.254, 2.343, 2.155])
    >>> run = segforce.run({"version": 1, "flow": {"type": "controlled-velocity"}},
    ...                    "runs/a", quick=True, progress=False)
    >>> run.intruder.attrs["units"]["segregation_force"]
    'N'
    >>> ax = run.profiles.plot(x="shear_rate", y="z")      # needs matplotlib

SI units throughout (m, kg, s, N, Pa); every table's units are in ``Run.units`` and
``NAME.units.csv`` beside it.
"""

from ._native import __version__
from ._law import coefficient_sets, f_g, f_k, friction, predict
from ._tables import Run, fit, plot, read_run, read_table, validate
from ._run import run

__all__ = [
    "__version__",
    "coefficient_sets",
    "f_g",
    "f_k",
    "fit",
    "friction",
    "plot",
    "predict",
    "Run",
    "read_run",
    "read_table",
    "run",
    "validate",
]
