//! The law's predictions written out for a person: the table of one prediction and the
//! CSV of a sweep over size ratios, numbers to six significant digits.

use std::fmt::Display;
use std::io::{self, Write};

use crate::{Intruder, LocalConditions, LocalFlowErrors, Prediction};

/// The prediction as a table a person reads: inputs, factors, forces and the verdict.
pub fn write_prediction_table(
    out: &mut dyn Write,
    coefficients_name: &str,
    conditions: &LocalConditions,
    intruder: &Intruder,
    errors: &LocalFlowErrors,
    prediction: &Prediction,
) -> io::Result<()> {
    let flow = &conditions.flow;
    let row = |out: &mut dyn Write, name: &str, symbol: &str, value: &dyn Display, unit: &str| {
        writeln!(out, "{name:<22}{symbol:<34}{value:>12}  {unit}")
    };
    // `± σ` after a value whose error was given.
    let with = |value: f64, stderr: f64| {
        if stderr > 0.0 {
            format!("{} ± {}", Sci(value), Sci(stderr))
        } else {
            Sci(value).to_string()
        }
    };
    writeln!(
        out,
        "segregation force, Jing et al. (2021) scaling law, coefficients {coefficients_name}"
    )?;
    row(out, "size ratio", "R = d_i/d", &intruder.size_ratio(), "")?;
    row(
        out,
        "density ratio",
        "R_rho = rho_i/rho",
        &intruder.density_ratio(),
        "",
    )?;
    row(
        out,
        "pressure",
        "p",
        &with(flow.pressure(), errors.pressure),
        "Pa",
    )?;
    row(
        out,
        "pressure gradient",
        "dp/dz",
        &with(flow.pressure_gradient(), errors.pressure_gradient),
        "Pa/m",
    )?;
    row(
        out,
        "shear rate",
        "gdot",
        &with(flow.shear_rate(), errors.shear_rate),
        "1/s",
    )?;
    row(
        out,
        "shear-rate gradient",
        "dgdot/dz",
        &with(flow.shear_rate_gradient(), errors.shear_rate_gradient),
        "1/(m s)",
    )?;
    row(
        out,
        "rescaled curvature",
        "(p/gdot) dgdot/dz",
        &Sci(flow.rescaled_curvature()),
        "Pa/m",
    )?;
    row(out, "gravity", "g_z", &Sci(conditions.gravity_z()), "m/s^2")?;
    row(out, "bed diameter", "d", &conditions.bed.diameter(), "m")?;
    row(
        out,
        "bed density",
        "rho",
        &conditions.bed.density(),
        "kg/m^3",
    )?;
    row(out, "gravity factor", "f_g(R)", &Sci(prediction.f_g), "")?;
    row(out, "kinematic factor", "f_k(R)", &Sci(prediction.f_k), "")?;
    row(
        out,
        "gravity force",
        "F_g = -f_g dp/dz V_i",
        &Sci(prediction.gravity),
        "N",
    )?;
    row(
        out,
        "kinematic force",
        "F_k = f_k (p/gdot) dgdot/dz V_i",
        &Sci(prediction.kinematic),
        "N",
    )?;
    row(
        out,
        "segregation force",
        "F_seg = F_g + F_k",
        &with(prediction.total, prediction.stderr),
        "N",
    )?;
    if prediction.coefficient_stderr > 0.0 {
        row(
            out,
            "  of its error, the",
            "coefficients' own",
            &Sci(prediction.coefficient_stderr),
            "N",
        )?;
    }
    row(
        out,
        "intruder weight",
        "m_i g_z",
        &Sci(prediction.weight),
        "N",
    )?;
    match prediction.ratio {
        Some(ratio) => row(out, "ratio", "F_seg/(m_i g_z)", &Sci(ratio), "")?,
        None => row(
            out,
            "ratio",
            "F_seg/(m_i g_z)",
            &"undefined",
            "(g_z = 0: the sign of F_seg decides)",
        )?,
    }
    writeln!(out, "{}", prediction.verdict)?;
    Ok(())
}

/// A sweep over size ratios as CSV, its conditions and rise-sink transitions as `#` lines.
pub fn write_sweep_table(
    out: &mut dyn Write,
    coefficients_name: &str,
    conditions: &LocalConditions,
    predictions: &[Prediction],
    transitions: &[f64],
) -> io::Result<()> {
    let flow = &conditions.flow;
    writeln!(
        out,
        "# coefficients {coefficients_name}; p = {} Pa, dp/dz = {} Pa/m, gdot = {} 1/s, \
         dgdot/dz = {} 1/(m s), g_z = {} m/s^2, d = {} m, rho = {} kg/m^3",
        Sci(flow.pressure()),
        Sci(flow.pressure_gradient()),
        Sci(flow.shear_rate()),
        Sci(flow.shear_rate_gradient()),
        Sci(conditions.gravity_z()),
        conditions.bed.diameter(),
        conditions.bed.density(),
    )?;
    writeln!(
        out,
        "R,f_g,f_k,gravity_N,kinematic_N,total_N,total_stderr_N,weight_N,ratio,verdict"
    )?;
    for p in predictions {
        let ratio = p
            .ratio
            .map_or_else(String::new, |ratio| Sci(ratio).to_string());
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            Sci(p.size_ratio),
            Sci(p.f_g),
            Sci(p.f_k),
            Sci(p.gravity),
            Sci(p.kinematic),
            Sci(p.total),
            Sci(p.stderr),
            Sci(p.weight),
            ratio,
            p.verdict
        )?;
    }
    let lo = predictions.first().map_or(0.0, |p| p.size_ratio);
    let hi = predictions.last().map_or(0.0, |p| p.size_ratio);
    if transitions.is_empty() {
        writeln!(
            out,
            "# no rise-sink transition for {} <= R <= {}",
            Sci(lo),
            Sci(hi)
        )?;
    } else {
        let at: Vec<String> = transitions.iter().map(|r| format!("{r:.4}")).collect();
        writeln!(
            out,
            "# rise-sink transition (F_seg = m_i g_z) at R = {}",
            at.join(", ")
        )?;
    }
    Ok(())
}

/// A number to six significant digits without trailing zeros; in exponent form outside
/// `1e-3 ≤ |x| < 1e6`; `inf` and `NaN` as such.
pub struct Sci(pub f64);

impl Display for Sci {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let value = self.0;
        if !value.is_finite() {
            return f.pad(&value.to_string());
        }
        let magnitude = if value == 0.0 {
            0
        } else {
            value.abs().log10().floor() as i32
        };
        if (-3..6).contains(&magnitude) {
            let decimals = (5 - magnitude) as usize;
            f.pad(trim_fraction(&format!("{value:.decimals$}")))
        } else {
            let text = format!("{value:.5e}");
            let (mantissa, exponent) = text.split_once('e').expect("exponent form has an e");
            f.pad(&format!("{}e{exponent}", trim_fraction(mantissa)))
        }
    }
}

/// `"19.870"` → `"19.87"`, `"1300.00"` → `"1300"`; integers are left alone.
fn trim_fraction(text: &str) -> &str {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::Sci;

    #[test]
    fn numbers_print_to_six_significant_digits() {
        assert_eq!(Sci(1300.0).to_string(), "1300");
        assert_eq!(Sci(19.87341234).to_string(), "19.8734");
        assert_eq!(Sci(-0.0012345678).to_string(), "-0.00123457");
        assert_eq!(Sci(0.0).to_string(), "0");
        assert_eq!(Sci(1.23456789e-5).to_string(), "1.23457e-5");
        assert_eq!(Sci(2.5e7).to_string(), "2.5e7");
        assert_eq!(Sci(-1.3e4).to_string(), "-13000");
    }
}
