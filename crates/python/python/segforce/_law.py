"""The scaling law on NumPy arrays: arguments broadcast as NumPy's operators do."""

import os
import warnings

import numpy as np

from . import _native

# The paper's reference curve, mu(I) = 0.36 + (0.94 - 0.36) / (0.8/I + 1).
MU_S, MU_2, I_0 = 0.36, 0.94, 0.8
# The study's material (paper section 2.3): d = 5 mm, rho = 2500 kg/m^3.
BED_DIAMETER, BED_DENSITY = 0.005, 2500.0


def coefficient_sets():
    """The coefficient sets segforce carries, ``{name: TOML text}``: ``jing2021`` is the
    paper's eqs. (3.4)-(3.5). A set of one's own copies that text with other numbers.

    >>> print(segforce.coefficient_sets()["jing2021"])  # doctest: +ELLIPSIS
    # Size-ratio factors of the segregation-force scaling law, ...
    [f_g]
    c1 = 1.43
    ...
    """
    return _native.coefficient_sets()


def _coefficients(coefficients):
    """TOML text of a coefficient set: None (the paper's), a built-in set's name, a path, or
    the text itself."""
    if coefficients is None:
        return None
    if isinstance(coefficients, str) and coefficients in _native.coefficient_sets():
        return _native.coefficient_sets()[coefficients]
    if isinstance(coefficients, os.PathLike) or (
        isinstance(coefficients, str) and "\n" not in coefficients
    ):
        with open(coefficients, encoding="utf-8") as f:
            return f.read()
    return coefficients


def _warn_if_extrapolated(size_ratio, coefficients_text):
    """A warning where a size ratio lies beyond those the set was fitted over."""
    measured = _native.measured_size_ratios(coefficients_text)
    if measured is None:
        return
    lo, hi = measured
    r = np.asarray(size_ratio, dtype=np.float64)
    outside = r[(r < lo) | (r > hi)]
    if outside.size:
        warnings.warn(
            f"R = {', '.join(f'{v:g}' for v in np.unique(outside)[:5])} outside the size ratios "
            f"the coefficients were fitted over ({lo:g} to {hi:g}): the law is extrapolated there",
            stacklevel=3,
        )


def _flat(*arrays):
    """The arrays broadcast together, each as a contiguous float64 vector, and the shape."""
    broadcast = np.broadcast_arrays(*[np.asarray(a, dtype=np.float64) for a in arrays])
    shape = broadcast[0].shape
    return [np.ascontiguousarray(a).ravel() for a in broadcast], shape


def _shaped(values, shape):
    return values.reshape(shape) if shape else values[0]


def f_g(size_ratio, coefficients=None):
    """The gravity factor f_g(R) of eq. (3.4) for R = d_i/d (dimensionless), broadcast over
    arrays as NumPy's operators are.

    ``coefficients``: None or "jing2021" for the paper's set, another name of
    :func:`coefficient_sets`, or a TOML file (or its text) in the format those sets show.

    >>> segforce.f_g([1.0, 2.0, 4.0]).round(3)
    array([1.826, 2.343, 1.875])
    """
    (r,), shape = _flat(size_ratio)
    text = _coefficients(coefficients)
    _warn_if_extrapolated(r, text)
    return _shaped(_native.factors(r, text)[0], shape)


def f_k(size_ratio, coefficients=None):
    """The kinematic factor f_k(R) of eq. (3.5) for R = d_i/d (dimensionless); it changes
    sign at R = 1. ``coefficients`` as for :func:`f_g`.

    >>> segforce.f_k([0.5, 1.0, 2.0]).round(3)
    array([-0.565,  0.   ,  0.625])
    """
    (r,), shape = _flat(size_ratio)
    text = _coefficients(coefficients)
    _warn_if_extrapolated(r, text)
    return _shaped(_native.factors(r, text)[1], shape)


def friction(inertial_number, mu_s=MU_S, mu_2=MU_2, i_0=I_0):
    """mu(I) = mu_s + (mu_2 - mu_s) / (i_0/I + 1) (dimensionless, of the dimensionless
    inertial number I): by default the paper's reference curve.

    >>> round(float(segforce.friction(0.1)), 4)
    0.4244
    """
    (i,), shape = _flat(inertial_number)
    return _shaped(_native.friction(i, mu_s, mu_2, i_0), shape)


def predict(
    size_ratio,
    pressure,
    pressure_gradient,
    shear_rate,
    shear_rate_gradient,
    gravity_z=9.81,
    density_ratio=1.0,
    bed_diameter=BED_DIAMETER,
    bed_density=BED_DENSITY,
    pressure_stderr=0.0,
    pressure_gradient_stderr=0.0,
    shear_rate_stderr=0.0,
    shear_rate_gradient_stderr=0.0,
    coefficients=None,
):
    """F_seg = -f_g(R) (dp/dz) V_i + f_k(R) (p/shear_rate)(d shear_rate/dz) V_i.

    Inputs in SI units with z up: p [Pa], dp/dz [Pa/m] (negative under gravity), shear rate
    [1/s], its gradient [1/(m s)], g_z [m/s^2], d [m], rho [kg/m^3]; the standard errors,
    where given, are propagated to ``segregation_force_stderr``. Returns a dict of arrays
    of the broadcast shape: ``f_g``, ``f_k``, ``gravity_scale`` and ``kinematic_scale`` [N],
    ``gravity`` and ``kinematic`` (the two parts) [N], ``segregation_force`` and its
    ``segregation_force_stderr`` [N], ``weight`` m_i g_z [N] and ``ratio`` F_seg/(m_i g_z)
    (NaN where g_z = 0). The intruder rises where ratio > 1. A size ratio beyond those the
    coefficient set was fitted over (0.2 to 7 for jing2021) is answered with a warning.

    >>> force = segforce.predict(size_ratio=[1.5, 3.0, 6.0], pressure=1000.0,
    ...                          pressure_gradient=-13000.0, shear_rate=20.0,
    ...                          shear_rate_gradient=-4000.0)
    >>> force["ratio"].round(2)
    array([...])
    """
    # The arguments by name, passed in the order the compiled half lists them.
    given = locals()
    columns, shape = _flat(*[given[name] for name in _native.PREDICT_INPUTS])
    text = _coefficients(coefficients)
    _warn_if_extrapolated(columns[0], text)
    result = _native.predict(columns, text)
    return {name: _shaped(values, shape) for name, values in result.items()}
