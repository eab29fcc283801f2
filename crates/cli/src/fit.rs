//! `segforce fit TABLE`: the paper's fits of a campaign's table, printed and written as JSON.

use anyhow::{Context, Result};
use clap::Args;
use segforce_campaign::fits::{self, Fits, Slope};
use segforce_campaign::COLLECTED;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct FitArgs {
    /// The table (`results.csv` of `segforce campaign collect`), or the campaign directory
    /// that holds it.
    table: PathBuf,
    /// Where the fits go as JSON [default: fits.json beside the table].
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

/// The table a path names: itself, or the collected table in that directory.
pub fn table_path(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(format!("{COLLECTED}.csv"))
    } else {
        path.to_path_buf()
    }
}

pub fn run(args: FitArgs) -> Result<()> {
    let table = table_path(&args.table);
    let rows = fits::read_rows(&table)?;
    let fits = fits::fit(&table.display().to_string(), &rows);
    let output = args
        .output
        .unwrap_or_else(|| table.with_file_name("fits.json"));
    let text = serde_json::to_string_pretty(&fits).context("writing the fits as JSON")?;
    segforce_samplers::write_atomically(&output, format!("{text}\n").as_bytes())?;
    print!("{}", report(&fits));
    println!("written to {}", output.display());
    Ok(())
}

fn slope_line(name: &str, slope: &Slope) -> String {
    let intercept = match (slope.intercept, slope.intercept_stderr) {
        (Some(c), Some(e)) => format!("; with an intercept: {c:.3e} ± {e:.1e} N"),
        _ => String::new(),
    };
    format!(
        "  {name} = {:.4} ± {:.4} (± {:.4} from the scatter), χ²/dof {:.2}, {} points{intercept}\n",
        slope.slope,
        slope.stderr,
        slope.stderr_from_scatter,
        slope.reduced_chi_squared,
        slope.points
    )
}

/// The fits in a few lines a reader takes in at once.
pub fn report(fits: &Fits) -> String {
    let mut out = format!("{} rows of {}\n", fits.rows, fits.table);
    for s in &fits.size_ratios {
        out.push_str(&format!("R = {} ({} rows)\n", s.size_ratio, s.rows));
        if let Some(k) = &s.kinematic {
            out.push_str(&slope_line(
                "f_k, F_seg vs (p/γ̇)(∂γ̇/∂z)V_i at g_z = 0 (fig. 4b)",
                k,
            ));
        }
        if let Some(g) = &s.gravity {
            out.push_str(&slope_line(
                "f_g, F_seg − f_k F_k vs −(∂p/∂z)V_i (fig. 5b)",
                g,
            ));
        }
        if let Some(c) = &s.combined {
            out.push_str(&format!(
                "  together: f_g = {:.4} ± {:.4}, f_k = {:.4} ± {:.4} (correlation {:.2}), χ²/dof {:.2}, {} points\n",
                c.f_g, c.f_g_stderr, c.f_k, c.f_k_stderr, c.correlation, c.reduced_chi_squared, c.points
            ));
        }
        for note in &s.notes {
            out.push_str(&format!("  not fitted: {note}\n"));
        }
    }
    for (name, form) in [
        ("f_g(R), eq. 3.4", &fits.f_g_form),
        ("f_k(R), eq. 3.5", &fits.f_k_form),
    ] {
        if let Some(form) = form {
            let parameters: Vec<String> = form
                .parameters
                .iter()
                .map(|(n, v, e)| format!("{n} = {v:.3} ± {e:.3}"))
                .collect();
            out.push_str(&format!(
                "{name} across {} size ratios: {}, χ²/dof {:.2}\n",
                form.size_ratios,
                parameters.join(", "),
                form.reduced_chi_squared
            ));
        }
    }
    for (which, check) in [
        ("", &fits.prediction),
        (" with the R = 2 fits", &fits.prediction_r2_fit),
    ] {
        if let Some(p) = check {
            out.push_str(&format!(
                "predicted{which} vs measured (fig. 6a), {} points: χ² per point {:.2}, {:.0} % \
                 within 2σ, RMS difference {:.2e} N, R² {:.3}; measured = ({:.3} ± {:.3}) × predicted\n",
                p.points,
                p.chi_squared_per_point,
                100.0 * p.within_two_sigma,
                p.rms_difference,
                p.coefficient_of_determination,
                p.slope.slope,
                p.slope.stderr
            ));
        }
    }
    for note in &fits.notes {
        out.push_str(&format!("note: {note}\n"));
    }
    out
}
