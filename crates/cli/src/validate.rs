//! `segforce validate`: runs or submits the validation campaigns, then reports them
//! ([`segforce_study::validation`]).

use anyhow::{bail, Result};
use clap::Args;
use segforce_study::validation::{self, Paths};
use std::path::PathBuf;

#[derive(Args)]
pub struct ValidateArgs {
    /// The smoke version (campaigns/validation/quick: tiny beds, short phases, a few cases)
    /// into target/validation-quick: the whole path in minutes, the numbers meaningless.
    #[arg(long)]
    quick: bool,
    /// Cases at once; the cores are split among them.
    #[arg(short, long, default_value_t = 1, value_parser = crate::thread_count)]
    jobs: usize,
    /// Report from the cases finished so far, without running any.
    #[arg(long)]
    report_only: bool,
    /// Only these campaigns (repeatable): force-scales, flows, chute-sweep, coverage,
    /// size-ratio.
    #[arg(long, value_name = "NAME")]
    only: Vec<String>,
    /// Where the campaigns, results.json and VALIDATION.md go [default: the repository's
    /// validation/ and VALIDATION.md; target/validation-quick with --quick].
    #[arg(short, long, value_name = "DIR")]
    output: Option<PathBuf>,
    /// Submit the unfinished cases to Slurm (one job array a campaign, as `campaign
    /// submit` does) instead of running them here, then report from those finished so far;
    /// once the jobs are done, `validate --report-only` reports them all.
    #[arg(long, conflicts_with_all = ["report_only", "jobs"])]
    slurm: bool,
    /// With --slurm: how each case runs as a task.
    #[command(flatten)]
    slurm_options: crate::campaign::SlurmArgs,
}

pub fn run(args: ValidateArgs) -> Result<()> {
    let root = std::env::current_dir()?;
    let paths = Paths::of_repository(&root, args.quick, args.output.as_deref());
    if !paths.campaigns.is_dir() {
        bail!(
            "{}: no validation campaigns here (run segforce validate from the repository's root)",
            paths.campaigns.display()
        );
    }
    if let Some(option) = args.slurm_options.first_given().filter(|_| !args.slurm) {
        bail!("{option}: a Slurm option, which needs --slurm");
    }
    for name in &args.only {
        if !validation::CAMPAIGNS.contains(&name.as_str()) {
            bail!(
                "--only {name}: not a validation campaign ({})",
                validation::CAMPAIGNS.join(", ")
            );
        }
    }
    validation::validate(&paths, args.quick, |name, campaign, dir| {
        let selected = args.only.is_empty() || args.only.iter().any(|o| o == name);
        if selected && args.slurm {
            segforce_campaign::executor::submit(
                campaign,
                dir,
                &format!("segforce-validate-{name}"),
                &args.slurm_options.options(),
                false,
            )?;
        } else if selected && !args.report_only {
            eprintln!(
                "validate: {name} ({} cases) in {}",
                campaign.cases.len(),
                dir.display()
            );
            segforce_campaign::executor::run_cases(campaign, dir, args.jobs)?;
        }
        Ok(())
    })?;
    println!("{}", paths.report.display());
    println!("{}", paths.out.join("results.json").display());
    Ok(())
}
