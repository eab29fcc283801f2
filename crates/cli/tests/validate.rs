//! `segforce validate --quick`: the whole validation path on tiny cases (the numbers mean
//! nothing; what is checked is that every entry is measured, reported and reproducible).

use std::path::Path;
use std::process::Command;

#[test]
fn the_quick_validation_measures_every_entry_and_a_rerun_changes_nothing() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = tempfile::tempdir().unwrap();
    let validate = || {
        let output = Command::new(env!("CARGO_BIN_EXE_segforce"))
            .current_dir(&root)
            .args(["validate", "--quick", "-j", "2", "-o"])
            .arg(out.path())
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        std::fs::read_to_string(out.path().join("results.json")).unwrap()
    };
    let first = validate();
    let results: serde_json::Value = serde_json::from_str(&first).unwrap();
    assert_eq!(results["schema"], "segforce-validation");
    for name in [
        "mu_i_max_rel_dev",
        "f_k_R2",
        "f_k_R2_intercept",
        "f_g_R2",
        "fig6_sign_agreement",
        "coverage_1sigma",
        "f_k_R1",
        "f_g_R1",
        "f_k_R3",
        "f_g_R3",
    ] {
        let entry = &results["entries"][name];
        for key in ["value", "stderr", "core_hours"] {
            let number = entry[key].as_f64();
            assert!(
                number.is_some_and(f64::is_finite),
                "{name}.{key}: {entry}; notes: {}",
                results["notes"]
            );
        }
        assert!(entry["runs"].as_u64().unwrap() >= 1, "{name}");
        assert!(entry["core_hours"].as_f64().unwrap() > 0.0, "{name}");
    }
    let report = std::fs::read_to_string(out.path().join("VALIDATION.md")).unwrap();
    assert!(report.contains("| `f_g_R2` | 2.280 |"), "{report}");
    assert!(report.contains("smoke version"), "{report}");
    let figure = out.path().join("force-scales/figures/fig5b-gravity.png");
    assert!(std::fs::metadata(&figure).unwrap().len() > 10_000);
    // Every case is done: a second validate runs nothing and reports the same.
    assert_eq!(validate(), first);
}

/// `validate --slurm` submits each campaign's unfinished cases to the one-node cluster that
/// scripts/test starts (scripts/slurm-cluster) and reports what has finished; once the jobs
/// are done, `--report-only` reports the very numbers of the campaign run here: each case's
/// summary is the same file. Ignored unless asked for (`--ignored`), as scripts/test does
/// once it has started the cluster; asked for without one (`SLURM_CONF` unset), it fails.
#[test]
#[ignore = "needs a Slurm cluster: scripts/test starts one and runs the Slurm tests"]
fn the_quick_coverage_on_slurm_reports_what_it_reports_here() {
    assert!(
        std::env::var_os("SLURM_CONF").is_some(),
        "no Slurm cluster (SLURM_CONF unset): start one with scripts/slurm-cluster start"
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let here = tempfile::tempdir().unwrap();
    let validate = |out: &str, extra: &[&str]| {
        let output = Command::new(env!("CARGO_BIN_EXE_segforce"))
            .current_dir(&root)
            .args(["validate", "--quick", "--only", "coverage", "-o"])
            .arg(here.path().join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8_lossy(&output.stdout).into_owned()
    };
    validate("local", &["-j", "2"]);
    let submitted = validate("slurm", &["--slurm"]);
    assert!(submitted.contains("submitted job array"), "{submitted}");
    let coverage = here.path().join("slurm/coverage");
    let started = std::time::Instant::now();
    loop {
        let status = Command::new(env!("CARGO_BIN_EXE_segforce"))
            .args(["campaign", "status"])
            .arg(&coverage)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&status.stdout);
        if !text
            .lines()
            .any(|l| l.starts_with("queued") || l.starts_with("running"))
        {
            assert!(text.contains("3 cases: 3 done"), "{text}");
            break;
        }
        assert!(
            started.elapsed().as_secs() < 600,
            "Slurm did not finish: {text}"
        );
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
    validate("slurm", &["--report-only"]);
    let results = |out: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(here.path().join(out).join("results.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    };
    // The same numbers; only the CPU time each case took may differ.
    assert!(results("local")["entries"]["coverage_1sigma"]["value"].is_f64());
    for key in ["value", "stderr", "runs", "about"] {
        assert_eq!(
            results("slurm")["entries"]["coverage_1sigma"][key],
            results("local")["entries"]["coverage_1sigma"][key],
            "{key}"
        );
    }
    for seed in 1..=3 {
        let summary = |out: &str| {
            std::fs::read(
                here.path()
                    .join(out)
                    .join(format!("coverage/seed={seed}/summary.json")),
            )
            .unwrap()
        };
        assert_eq!(summary("slurm"), summary("local"), "seed {seed}");
    }
}

/// A Slurm option without --slurm (it would be ignored), or a campaign that is not one, is
/// refused in one line before anything runs.
#[test]
fn validate_refuses_options_it_cannot_honour() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = tempfile::tempdir().unwrap();
    for (args, expected) in [
        (
            &["--time", "1:00"][..],
            "--time: a Slurm option, which needs --slurm",
        ),
        (
            &["--only", "chutes"][..],
            "--only chutes: not a validation campaign",
        ),
    ] {
        let output = Command::new(env!("CARGO_BIN_EXE_segforce"))
            .current_dir(&root)
            .args(["validate", "--quick", "-o"])
            .arg(out.path())
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
}
