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
