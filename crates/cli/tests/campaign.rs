//! `segforce campaign`: a campaign file's cases run, skipped once done, resumed once
//! stopped, gathered into one table; a bad case refuses the whole campaign before anything
//! runs.

use std::path::Path;
use std::process::{Command, Output};

/// A tiny bed with phases of a few hundredths of a second (as the run tests').
const BASE: &str = "version = 1\nseed = 7\n[domain]\nlength = 10\nwidth = 8\ndepth = 16\n\
    [flow]\nnormalized_curvature = 2\ngravity = 9.81\n\
    [time]\nsettling = 0.25\nshear_ramp = 0.01\ntransient = 0.03\naveraging = 0.05\n\
    [sampling]\nprofile_interval = 0.005\nsnapshot_interval = 0\n";

fn segforce(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_segforce"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_campaign_runs_its_cases_resumes_them_and_gathers_one_table() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    std::fs::write(here.join("base.toml"), BASE).unwrap();
    std::fs::write(
        here.join("sweep.toml"),
        "version = 1\nbase = \"base.toml\"\nreplicas = 2\n[vary]\n\
         \"flow.overburden_pressure\" = { from = 1000, to = 1500, step = 500 }\n",
    )
    .unwrap();
    let names = [
        "overburden_pressure=1000.0_seed=7",
        "overburden_pressure=1000.0_seed=8",
        "overburden_pressure=1500.0_seed=7",
        "overburden_pressure=1500.0_seed=8",
    ];
    // One case stopped part-way beforehand, as an interrupted campaign leaves it.
    let scenario = "runs/sweep/stopped.toml";
    std::fs::create_dir_all(here.join("runs/sweep")).unwrap();
    std::fs::write(
        here.join(scenario),
        BASE.replace("seed = 7", "seed = 8")
            .replace("[flow]\n", "[flow]\noverburden_pressure = 1500.0\n"),
    )
    .unwrap();
    let stopped = format!("runs/sweep/{}", names[3]);
    let out = segforce(
        here,
        &["run", scenario, "-o", &stopped, "--stop-at-step", "27000"],
    );
    assert_eq!(out.status.code(), Some(3));
    let out = segforce(here, &["campaign", "run", "sweep.toml", "-j", "2"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("4 cases") && err.contains("4/4 done"), "{err}");
    for name in names {
        assert!(
            here.join("runs/sweep")
                .join(name)
                .join("summary.json")
                .exists(),
            "{name}"
        );
    }
    let log = std::fs::read_to_string(here.join(&stopped).join("log.txt")).unwrap();
    assert!(
        log.contains("stopped at step"),
        "the stopped case was resumed: {log}"
    );
    // Rerun: nothing left to do.
    let out = segforce(here, &["campaign", "run", "sweep.toml"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("4 done, 0 to run"));
    let out = segforce(here, &["campaign", "collect", "runs/sweep"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = std::fs::read_to_string(here.join("runs/sweep/results.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..4],
        ["case", "intruder", "flow.overburden_pressure", "seed"]
    );
    assert!(header.contains(&"segregation_force [N]") && header.contains(&"predicted_force [N]"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[2][2].parse::<f64>().unwrap(), 1500.0);
    assert_eq!(rows[3][3].parse::<f64>().unwrap(), 8.0);
    assert!(here.join("runs/sweep/results.parquet").exists());
}

#[test]
fn one_bad_case_refuses_the_campaign_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    std::fs::write(here.join("base.toml"), BASE).unwrap();
    for (campaign, words) in [
        (
            "[vary]\n\"flow.overburden_pressure\" = [1000, -5]\n",
            vec![
                "case `overburden_pressure=-5`",
                "flow.overburden_pressure",
                "positive",
            ],
        ),
        (
            "[vary]\n\"flow.overburdn_pressure\" = [1000]\n",
            vec!["case `overburdn_pressure=1000`", "unknown field"],
        ),
        (
            "[zip]\n\"flow.gravity\" = [0, 5]\n\"flow.shear_rate\" = [10]\n",
            vec!["[zip]", "as long"],
        ),
        (
            "[vary]\n\"flow.gravity\" = { from = 5, to = 0, step = 1 }\n",
            vec!["flow.gravity", "range"],
        ),
    ] {
        std::fs::write(
            here.join("c.toml"),
            format!("version = 1\nbase = \"base.toml\"\n{campaign}"),
        )
        .unwrap();
        let out = segforce(here, &["campaign", "run", "c.toml"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        for word in words {
            assert!(err.contains(word), "{campaign}: {err} lacks {word}");
        }
        assert!(!here.join("runs").exists(), "nothing written");
    }
}

/// `run --set KEY=VALUE` sets a scenario key with the file's checks; the run directory's
/// resolved scenario holds the value, so that a resume continues the same scenario.
#[test]
fn run_set_overrides_a_scenario_key() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    std::fs::write(here.join("base.toml"), BASE).unwrap();
    let out = segforce(
        here,
        &[
            "run",
            "base.toml",
            "-o",
            "r",
            "--set",
            "seed=9",
            "--set",
            "flow.gravity=5",
            "--stop-at-step",
            "10",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let resolved = std::fs::read_to_string(here.join("r/scenario.resolved.toml")).unwrap();
    assert!(
        resolved.contains("seed = 9") && resolved.contains("gravity = 5.0"),
        "{resolved}"
    );
    let out = segforce(
        here,
        &[
            "run",
            "base.toml",
            "-o",
            "bad",
            "--set",
            "flow.shear_rate=-1",
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--set flow.shear_rate=-1") && err.contains("flow.shear_rate"),
        "{err}"
    );
    assert!(!here.join("bad").exists());
}
