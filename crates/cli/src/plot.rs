//! `segforce plot PATH`: the paper's figures ([`segforce_study::paper_figures`]) of a run
//! directory or a campaign's table.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use segforce_campaign::fits;
use segforce_study::paper_figures::{measured, run_figures, table_figures};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct PlotArgs {
    /// A run directory, or a campaign's table (`results.csv`) or directory.
    path: PathBuf,
    /// Where the figures go [default: figures/ in the run or campaign directory].
    #[arg(short, long, value_name = "DIR")]
    output: Option<PathBuf>,
    /// The image format(s).
    #[arg(long, value_enum, default_value_t = Format::Both)]
    format: Format,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Png,
    Svg,
    Both,
}

pub fn run(args: PlotArgs) -> Result<()> {
    let formats: &[&str] = match args.format {
        Format::Png => &["png"],
        Format::Svg => &["svg"],
        Format::Both => &["png", "svg"],
    };
    let is_run = segforce_analysis::RunDir::new(&args.path).is_finished();
    let home = if args.path.is_dir() {
        args.path.clone()
    } else {
        args.path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    };
    let table = crate::fit::table_path(&args.path);
    if !is_run && !table.exists() {
        bail!(
            "{}: neither a run directory (summary.json, run_info.json) nor a campaign's table \
             (run `segforce campaign collect` first)",
            args.path.display()
        );
    }
    if !is_run && measured(&fits::read_rows(&table)?).next().is_none() {
        bail!(
            "{}: no row with a measured F_seg and its error (empty, or all NaN): nothing to \
             draw; collect the campaign once cases have finished",
            table.display()
        );
    }
    let out = args.output.unwrap_or_else(|| home.join("figures"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let written = if is_run {
        run_figures(&args.path, &out, formats)?
    } else {
        table_figures(&table, &out, formats)?
    };
    for path in written {
        println!("{}", path.display());
    }
    Ok(())
}
