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

/// A CSV table's header and rows, split at commas (the tables here quote nothing).
fn csv_table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect());
    let header = lines.next().unwrap();
    (header, lines.collect())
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
    // One case stopped part-way beforehand, as an interrupted campaign leaves it (beside
    // its list of cases, which the campaign writes anew).
    let scenario = "stopped.toml";
    std::fs::create_dir_all(here.join("runs/sweep")).unwrap();
    std::fs::write(here.join("runs/sweep/cases.json"), "[]").unwrap();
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
    let (header, rows) = csv_table(&here.join("runs/sweep/results.csv"));
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    assert_eq!(
        &header[..5],
        [
            "case",
            "case_number",
            "intruder",
            "flow.overburden_pressure",
            "seed"
        ]
    );
    assert!(header.contains(&"segregation_force") && header.contains(&"predicted_force"));
    assert!(!header.contains(&"part"), "one unnamed part: {header:?}");
    let units = std::fs::read_to_string(here.join("runs/sweep/results.units.csv")).unwrap();
    assert!(units.contains("\nsegregation_force,N\n"), "{units}");
    assert!(units.contains("\nflow.overburden_pressure,Pa\n"), "{units}");
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[2][0], "overburden_pressure=1500.0_seed=7");
    assert_eq!(rows[2][3].parse::<f64>().unwrap(), 1500.0);
    assert_eq!(rows[3][4].parse::<f64>().unwrap(), 8.0);
    assert!(here.join("runs/sweep/results.parquet").exists());
}

/// A campaign of named parts says in its table which part each row comes from.
#[test]
fn the_table_of_a_campaign_in_parts_names_each_rows_part() {
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    std::fs::write(here.join("base.toml"), BASE).unwrap();
    std::fs::write(
        here.join("parts.toml"),
        "version = 1\n\
         [[part]]\nname = \"calm\"\nbase = \"base.toml\"\nset = { \"flow.gravity\" = 0.0 }\n\
         [[part]]\nname = \"heavy\"\nbase = \"base.toml\"\n\
         vary = { \"flow.gravity\" = [15.0] }\n",
    )
    .unwrap();
    let out = segforce(here, &["campaign", "run", "parts.toml", "-j", "2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = csv_table(&here.join("runs/parts/results.csv"));
    let part = header
        .iter()
        .position(|h| h == "part")
        .expect("a part column");
    let gravity = header.iter().position(|h| h == "flow.gravity").unwrap();
    let cells: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[part].as_str(), r[gravity].as_str()))
        .collect();
    assert_eq!(cells, [("calm", "NaN"), ("heavy", "1.5e1")]);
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
            vec!["case `overburdn_pressure=1000`", "an unknown key"],
        ),
        (
            "[vary]\n\"intruder.size_ratio\" = [2, 0.2]\n",
            vec![
                "case `size_ratio=0.2`",
                "exceeds the limit",
                "Rayleigh time",
            ],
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

/// Every campaign file the repository ships plans: each case resolves and passes the checks a
/// run makes before it starts, the time step's limits among them.
#[test]
fn every_shipped_campaign_plans() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns");
    let mut folders = vec![root.clone()];
    let mut files = Vec::new();
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else if path.extension().is_some_and(|e| e == "toml") {
                files.push(path);
            }
        }
    }
    assert!(files.len() >= 10, "{files:?}");
    for file in files {
        let out = segforce(&root, &["campaign", "plan", file.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}: {}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        );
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

/// The campaign the CI runs: `campaigns/smoke.toml`, six tiny cases.
const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../campaigns/smoke.toml");

fn ok(out: &Output) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    text
}

/// What `fit` and `plot` make of a collected campaign, checked against its table: the fits
/// name every fit of the smoke campaign, each figure is a PNG with pixels drawn, and the
/// points fig. 6a plots are the table's (predicted, measured) pairs.
fn fit_and_plot(here: &Path, dir: &str) {
    let out = segforce(here, &["fit", dir]);
    let text = ok(&out);
    assert!(
        text.contains("R = 2 (6 rows)") && text.contains("fig. 6a"),
        "{text}"
    );
    let fits: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(here.join(dir).join("fits.json")).unwrap())
            .unwrap();
    let r2 = &fits["size_ratios"][0];
    for fit in ["kinematic", "gravity", "combined"] {
        assert!(r2[fit].is_object(), "{fit} missing: {r2}");
    }
    assert!(r2["kinematic"]["stderr"].as_f64().unwrap() > 0.0);
    assert_eq!(fits["prediction"]["points"], 6);
    let out = segforce(here, &["plot", dir, "--format", "png"]);
    ok(&out);
    let figures = here.join(dir).join("figures");
    for name in [
        "fig4b-kinematic",
        "fig5b-gravity",
        "fig6a-predicted",
        "fig10-rise-sink",
        "mu-of-i",
    ] {
        let png = std::fs::read(figures.join(format!("{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{name}: not a PNG");
        assert!(
            png.len() > 10_000,
            "{name}: {} bytes, an empty canvas?",
            png.len()
        );
    }
    assert!(
        !figures.join("fig8-size-ratio.png").exists(),
        "a fig. 8 drawn from one size ratio"
    );
    let table = std::fs::read_to_string(here.join(dir).join("results.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (predicted, measured) = (at("predicted_force"), at("segregation_force"));
    let mut expected: Vec<(f64, f64)> = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (
                cells[predicted].parse().unwrap(),
                cells[measured].parse().unwrap(),
            )
        })
        .collect();
    let plotted_text = std::fs::read_to_string(figures.join("fig6a-predicted.csv")).unwrap();
    let mut plotted: Vec<(f64, f64)> = plotted_text
        .lines()
        .skip(1)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (cells[2].parse().unwrap(), cells[3].parse().unwrap())
        })
        .collect();
    expected.sort_by(|a, b| a.partial_cmp(b).unwrap());
    plotted.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(plotted, expected, "fig. 6a plots the table's points");
}

/// A campaign killed (SIGKILL, every process of it) midway and run again ends with the
/// table of one never interrupted, to the bit; status, fit and plot work on it.
#[test]
fn a_campaign_killed_midway_and_rerun_ends_with_the_same_table() {
    use std::os::unix::process::CommandExt;
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    let out = segforce(here, &["campaign", "run", SMOKE, "-o", "whole", "-j", "2"]);
    ok(&out);
    ok(&segforce(here, &["campaign", "collect", "whole"]));
    let status = ok(&segforce(here, &["campaign", "status", "whole"]));
    assert!(status.contains("6 cases: 6 done"), "{status}");
    fit_and_plot(here, "whole");

    let mut child = Command::new(env!("CARGO_BIN_EXE_segforce"))
        .current_dir(here)
        .args(["campaign", "run", SMOKE, "-o", "killed", "-j", "2"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    // Kill once some case has finished and others are under way.
    let done = |d: &str| {
        std::fs::read_dir(here.join(d))
            .map(|e| {
                e.filter_map(Result::ok)
                    .filter(|e| e.path().join("summary.json").exists())
                    .count()
            })
            .unwrap_or(0)
    };
    let started = std::time::Instant::now();
    while done("killed") < 2 && started.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let group = libc::pid_t::try_from(child.id()).unwrap();
    assert!(group > 1);
    // SAFETY: kill(2) of the campaign's own process group (made by `process_group(0)`).
    assert_eq!(unsafe { libc::kill(-group, libc::SIGKILL) }, 0);
    child.wait().unwrap();
    let left = done("killed");
    assert!((2..6).contains(&left), "{left} cases done when killed");
    let out = segforce(here, &["campaign", "status", "killed"]);
    assert_eq!(
        out.status.code(),
        Some(4),
        "status of an unfinished campaign"
    );
    let status = ok_or_unfinished(&out);
    assert!(status.contains(&format!("{left} done")), "{status}");
    let out = segforce(here, &["campaign", "run", SMOKE, "-o", "killed", "-j", "2"]);
    let err = ok(&out);
    assert!(err.contains(&format!("{left} done")), "{err}");
    ok(&segforce(here, &["campaign", "collect", "killed"]));
    assert_eq!(
        std::fs::read(here.join("killed/results.csv")).unwrap(),
        std::fs::read(here.join("whole/results.csv")).unwrap(),
        "the rerun's table is the uninterrupted one's"
    );
}

/// Waits until `campaign status DIR` shows no case queued or running; returns the status.
fn settled(here: &Path, dir: &str) -> String {
    let started = std::time::Instant::now();
    loop {
        let status = ok_or_unfinished(&segforce(here, &["campaign", "status", dir]));
        let busy = status
            .lines()
            .any(|l| l.starts_with("queued") || l.starts_with("running"));
        if !busy {
            return status;
        }
        assert!(
            started.elapsed().as_secs() < 600,
            "Slurm did not finish: {status}"
        );
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
}

/// `campaign status` exits 4 while cases are unfinished: its output either way.
fn ok_or_unfinished(out: &Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        matches!(out.status.code(), Some(0 | 4)),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// The smoke campaign on the one-node Slurm cluster `.ci/run` starts (scripts/slurm-cluster):
/// submitted with a time limit that stops every case at a checkpoint, submitted again to
/// resume them, and then the same table as the campaign run here; status, collect, fit and
/// plot on it. Ignored unless asked for (`--ignored`), as scripts/test does once it has
/// started the cluster; asked for without one (`SLURM_CONF` unset), it fails.
#[test]
#[ignore = "needs a Slurm cluster: scripts/test starts one and runs the Slurm tests"]
fn the_same_campaign_on_slurm_stops_at_its_time_limit_resumes_and_ends_with_the_same_table() {
    assert!(
        std::env::var_os("SLURM_CONF").is_some(),
        "no Slurm cluster (SLURM_CONF unset): start one with scripts/slurm-cluster start"
    );
    let dir = tempfile::tempdir().unwrap();
    let here = dir.path();
    ok(&segforce(
        here,
        &["campaign", "run", SMOKE, "-o", "local", "-j", "2"],
    ));
    ok(&segforce(here, &["campaign", "collect", "local"]));
    // A one-minute limit less 59 s: every case stops at a checkpoint 1 s in (a smoke case
    // now finishes within 3 s on this machine).
    let out = segforce(
        here,
        &[
            "campaign",
            "submit",
            SMOKE,
            "-o",
            "slurm",
            "--time",
            "1",
            "--stop-before",
            "59",
        ],
    );
    let text = ok(&out);
    assert!(
        text.contains("submitted job array") && text.contains("6 case(s)"),
        "{text}"
    );
    let script = std::fs::read_to_string(here.join("slurm/slurm/array-1.sh")).unwrap();
    assert!(
        script.contains("#SBATCH --time=1") && script.contains("--max-wall-time 1"),
        "{script}"
    );
    let status = settled(here, "slurm");
    assert!(
        status.lines().any(|l| l.starts_with("stopped ")),
        "no case stopped at its limit: {status}"
    );
    // Each task's output file holds its run's output and how the case ended.
    let outputs: String = std::fs::read_dir(here.join("slurm/slurm"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().ends_with(".out"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap())
        .collect();
    assert!(
        outputs.contains("stopped at a checkpoint: submitting")
            && outputs.contains("segforce campaign submit"),
        "{outputs}"
    );
    assert!(
        status.contains("`segforce campaign submit FILE -o DIR` with this campaign's file"),
        "{status}"
    );
    let out = segforce(here, &["campaign", "submit", SMOKE, "-o", "slurm"]);
    let text = ok(&out);
    assert!(
        text.contains("submitted job array")
            && text.contains("of them resuming from their checkpoints")
            && !text.contains(" 0 of them resuming"),
        "{text}"
    );
    let status = settled(here, "slurm");
    assert!(status.contains("6 cases: 6 done"), "{status}");
    // Nothing left: a third submit submits nothing.
    let text = ok(&segforce(
        here,
        &["campaign", "submit", SMOKE, "-o", "slurm"],
    ));
    assert!(text.contains("nothing to submit"), "{text}");
    ok(&segforce(here, &["campaign", "collect", "slurm"]));
    assert_eq!(
        std::fs::read(here.join("slurm/results.csv")).unwrap(),
        std::fs::read(here.join("local/results.csv")).unwrap(),
        "the cluster's table is the local one's"
    );
    for case in std::fs::read_dir(here.join("local"))
        .unwrap()
        .filter_map(Result::ok)
    {
        let summary = case.path().join("summary.json");
        if summary.exists() {
            let name = case.file_name();
            assert_eq!(
                std::fs::read(&summary).unwrap(),
                std::fs::read(here.join("slurm").join(&name).join("summary.json")).unwrap(),
                "{name:?}: the case stopped by its time limit ends with the summary of one never stopped"
            );
        }
    }
    fit_and_plot(here, "slurm");
    fit_and_plot(here, "local");
}
