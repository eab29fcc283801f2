"""segforce from Python: the segregation-force scaling law of Jing et al. (J. Fluid Mech.
2021) on NumPy arrays, segforce's run directories and campaign tables as DataFrames, and
runs of a scenario.

    >>> import segforce
    >>> segforce.f_g([1.5, 2.0, 3.0])            # eq. (3.4)
    >>> run = segforce.run({"version": 1, "flow": {"kind": "controlled_velocity"}}, "runs/a")
    >>> run.profiles.plot(x="shear_rate", y="z")

SI units throughout (m, kg, s, N, Pa); every table's units are in ``Run.units`` and
``NAME.units.csv`` beside it.
"""

from ._native import __version__
from ._law import f_g, f_k, friction, predict
from ._tables import Run, read_run, read_table
from ._run import run

__all__ = [
    "__version__",
    "f_g",
    "f_k",
    "friction",
    "predict",
    "Run",
    "read_run",
    "read_table",
    "run",
]
