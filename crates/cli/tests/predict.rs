//! `segforce predict` end to end: the binary as a user or a script runs it.

use std::path::PathBuf;
use std::process::{Command, Output};

fn segforce(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_segforce"))
        .arg("predict")
        .args(args)
        .output()
        .expect("the segforce binary runs")
}

fn stdout(output: &Output) -> String {
    assert!(
        output.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout.clone()).unwrap()
}

/// The verdict line, which scripts grep for: the word alone on its line.
fn verdict(args: &[&str]) -> String {
    let text = stdout(&segforce(args));
    let verdicts: Vec<&str> = text
        .lines()
        .filter(|line| ["rise", "sink", "balanced", "undecided"].contains(line))
        .collect();
    assert_eq!(verdicts.len(), 1, "one verdict line in:\n{text}");
    verdicts[0].to_owned()
}

/// A file in this test binary's scratch folder, unique per test.
fn scratch(name: &str) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("segforce-predict");
    std::fs::create_dir_all(&path).unwrap();
    path.join(name)
}

/// Runs with bad input and returns stderr after checking the exit code 2 and the one line.
fn rejected(args: &[&str]) -> String {
    let output = segforce(args);
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert_eq!(
        output.status.code(),
        Some(2),
        "exit code for {args:?}, stderr: {stderr}"
    );
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    stderr
}

/// Errors on the inputs reach the force: a chute intruder of R = 1.1 rises by its sign, but
/// not by more than two standard errors once dp/dz is known to 3000 Pa/m; the JSON holds
/// the propagated error, and a flag overrides the same key of an --input file.
#[test]
fn errors_on_the_inputs_make_a_close_verdict_undecided() {
    let chute = ["--example", "chute-24deg", "--size-ratio", "1.1"];
    assert_eq!(verdict(&chute), "rise");
    let uncertain = [&chute[..], &["--pressure-gradient-stderr", "3000"]].concat();
    assert_eq!(verdict(&uncertain), "undecided");
    let json: serde_json::Value =
        serde_json::from_str(&stdout(&segforce(&[&uncertain[..], &["--json"]].concat()))).unwrap();
    // f_g(1.1) V_i σ: only dp/dz has an error, and F_g is linear in it.
    let expected =
        json["f_g"].as_f64().unwrap() * json["gravity_scale"].as_f64().unwrap() / 13000.0 * 3000.0;
    let stderr = json["stderr"].as_f64().unwrap();
    assert!(
        (stderr - expected).abs() < 1e-12 * expected,
        "{stderr} vs {expected}"
    );
    assert_eq!(json["inputs"]["errors"]["pressure_gradient"], 3000.0);
    let file = scratch("errors.toml");
    std::fs::write(
        &file,
        "pressure = 1300.0\npressure_gradient = -13000.0\nshear_rate = 20.0\n\
         shear_rate_gradient = 0.0\ngravity_z = 8.96\nsize_ratio = 1.1\n\
         pressure_gradient_stderr = 3000.0\n",
    )
    .unwrap();
    let file = file.to_str().unwrap();
    assert_eq!(verdict(&["--input", file]), "undecided");
    assert_eq!(
        verdict(&["--input", file, "--pressure-gradient-stderr", "0"]),
        "rise"
    );
    let negative = rejected(&[&chute[..], &["--shear-rate-stderr", "-1"]].concat());
    assert!(negative.contains("shear_rate_stderr"), "{negative}");
}

#[test]
fn chute_small_large_intruder_rises() {
    assert_eq!(
        verdict(&["--example", "chute-24deg", "--size-ratio", "2"]),
        "rise"
    );
}

#[test]
fn chute_very_large_intruder_sinks() {
    assert_eq!(
        verdict(&["--example", "chute-24deg", "--size-ratio", "6"]),
        "sink"
    );
}

#[test]
fn wall_driven_very_large_intruder_still_rises() {
    assert_eq!(
        verdict(&["--example", "wall-driven", "--size-ratio", "6"]),
        "rise"
    );
}

#[test]
fn json_output_parses_and_is_consistent() {
    let text = stdout(&segforce(&[
        "--example",
        "chute-24deg",
        "--size-ratio",
        "2",
        "--json",
    ]));
    let report: serde_json::Value = serde_json::from_str(&text).unwrap();
    let number = |key: &str| {
        report[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} in {report}"))
    };
    assert_eq!(report["verdict"], "rise");
    assert!((number("gravity") + number("kinematic") - number("total")).abs() < 1e-15);
    assert!((number("total") / number("weight") - number("ratio")).abs() < 1e-12);
    assert_eq!(report["inputs"]["intruder"]["size_ratio"], 2.0);
    assert_eq!(report["inputs"]["flow"]["pressure_gradient"], -13000.0);
    assert_eq!(report["coefficients"], "jing2021");
    assert_eq!(report["units"]["total"], "N");
}

#[test]
fn input_file_gives_the_same_answer_as_flags_and_flags_override_it() {
    let flags = [
        "--size-ratio",
        "3",
        "--pressure",
        "1900",
        "--pressure-gradient",
        "-4000",
        "--shear-rate",
        "20",
        "--shear-rate-gradient",
        "347",
        "--gravity-z",
        "3",
        "--json",
    ];
    let path = scratch("flow.toml");
    std::fs::write(
        &path,
        "size_ratio = 3.0\npressure = 1900.0\npressure_gradient = -4000.0\nshear_rate = 20.0\n\
         shear_rate_gradient = 347.0\ngravity_z = 3.0\n",
    )
    .unwrap();
    let from_flags = stdout(&segforce(&flags));
    let from_file = stdout(&segforce(&["--input", path.to_str().unwrap(), "--json"]));
    assert_eq!(from_flags, from_file);
    let overridden: serde_json::Value = serde_json::from_str(&stdout(&segforce(&[
        "--input",
        path.to_str().unwrap(),
        "--size-ratio",
        "5",
        "--json",
    ])))
    .unwrap();
    assert_eq!(overridden["size_ratio"], 5.0);
}

#[test]
fn without_gravity_the_sign_of_the_force_decides() {
    let silo = [
        "--pressure",
        "1000",
        "--pressure-gradient",
        "0",
        "--shear-rate",
        "30",
        "--shear-rate-gradient",
        "-500",
        "--gravity-z",
        "0",
        "--size-ratio",
    ];
    let large: Vec<&str> = silo.iter().copied().chain(["2"]).collect();
    let small: Vec<&str> = silo.iter().copied().chain(["0.5"]).collect();
    // Shear rate grows downward: large intruders go toward it, small ones away.
    assert_eq!(verdict(&large), "sink");
    assert_eq!(verdict(&small), "rise");
}

#[test]
fn sweep_prints_one_row_per_size_ratio_and_the_chute_crossover() {
    let text = stdout(&segforce(&[
        "--example",
        "chute-24deg",
        "--sweep-r",
        "0.2:8:0.1",
    ]));
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(
        rows[0],
        "R,f_g,f_k,gravity_N,kinematic_N,total_N,total_stderr_N,weight_N,ratio,verdict"
    );
    assert_eq!(rows.len() - 1, 79, "R = 0.2, 0.3, ..., 8");
    assert!(rows[1].starts_with("0.2,") && rows[79].starts_with("8,"));
    let transitions = text
        .lines()
        .find_map(|l| l.strip_prefix("# rise-sink transition (F_seg = m_i g_z) at R = "))
        .expect("a transition line");
    let crossovers: Vec<f64> = transitions
        .split(", ")
        .map(|r| r.parse().unwrap())
        .collect();
    assert!(
        crossovers.iter().any(|r| (3.0..5.0).contains(r)),
        "{crossovers:?}"
    );
}

#[test]
fn sweep_json_is_an_array() {
    let text = stdout(&segforce(&[
        "--example",
        "wall-driven",
        "--sweep-r",
        "1:8:0.5",
        "--json",
    ]));
    let rows: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(rows.len(), 15);
    assert_eq!(rows[14]["size_ratio"], 8.0);
    assert_eq!(rows[14]["verdict"], "rise");
}

#[test]
fn plot_writes_a_png() {
    let path = scratch("ratio.png");
    let _ = std::fs::remove_file(&path);
    stdout(&segforce(&[
        "--example",
        "chute-24deg",
        "--sweep-r",
        "0.2:8:0.1",
        "--plot",
        path.to_str().unwrap(),
    ]));
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    assert!(
        bytes.len() > 10_000,
        "{} bytes: an empty canvas?",
        bytes.len()
    );
}

#[test]
fn plot_writes_an_svg() {
    let path = scratch("ratio.svg");
    let _ = std::fs::remove_file(&path);
    stdout(&segforce(&[
        "--example",
        "wall-driven",
        "--sweep-r",
        "0.2:8:0.1",
        "--plot",
        path.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("<svg") && text.contains("F_seg / (m_i g_z)"));
}

#[test]
fn non_positive_size_ratio_is_rejected_by_name() {
    for value in ["0", "-2"] {
        let stderr = rejected(&["--example", "chute-24deg", "--size-ratio", value]);
        assert!(stderr.contains("size_ratio"), "{stderr}");
    }
}

#[test]
fn non_positive_pressure_is_rejected_by_name() {
    for value in ["0", "-1500"] {
        let stderr = rejected(&[
            "--example",
            "chute-24deg",
            "--size-ratio",
            "2",
            "--pressure",
            value,
        ]);
        assert!(stderr.contains("pressure must be positive"), "{stderr}");
    }
}

#[test]
fn non_positive_shear_rate_is_rejected_by_name() {
    for value in ["0", "-20"] {
        let stderr = rejected(&[
            "--example",
            "chute-24deg",
            "--size-ratio",
            "2",
            "--shear-rate",
            value,
        ]);
        assert!(stderr.contains("shear_rate must be positive"), "{stderr}");
    }
}

#[test]
fn missing_quantity_is_named() {
    let stderr = rejected(&[
        "--size-ratio",
        "2",
        "--pressure-gradient",
        "-1e4",
        "--shear-rate",
        "20",
        "--shear-rate-gradient",
        "0",
    ]);
    assert!(stderr.contains("missing pressure"), "{stderr}");
    let stderr = rejected(&["--example", "wall-driven"]);
    assert!(stderr.contains("missing size_ratio"), "{stderr}");
}

#[test]
fn unknown_key_in_a_coefficient_file_is_named() {
    let path = scratch("coefficients.toml");
    std::fs::write(
        &path,
        "[f_g]\nc1 = 1.43\nR1 = 0.92\nc2 = 3.55\nR2 = 2.94\n\
         [f_k]\nf_inf = 0.19\nR1 = 0.59\nc2 = 3.63\nR2 = 5.48\nR3 = 1.0\n",
    )
    .unwrap();
    let stderr = rejected(&[
        "--example",
        "chute-24deg",
        "--size-ratio",
        "2",
        "--coefficients",
        path.to_str().unwrap(),
    ]);
    assert!(stderr.contains("unknown field `R3`"), "{stderr}");
}

#[test]
fn user_coefficients_change_the_answer() {
    // A set whose gravity factor is Archimedes' alone (c1 = c2 = 0, f_g = 1) and no kinematic
    // force: a bed-material intruder then sinks at any size, since phi < 1.
    let path = scratch("archimedes.toml");
    std::fs::write(
        &path,
        "[f_g]\nc1 = 0.0\nR1 = 1.0\nc2 = 0.0\nR2 = 1.0\n[f_k]\nf_inf = 0.0\nR1 = 1.0\nc2 = 0.0\nR2 = 1.0\n",
    )
    .unwrap();
    let coefficients = path.to_str().unwrap();
    assert_eq!(
        verdict(&[
            "--example",
            "chute-24deg",
            "--size-ratio",
            "2",
            "--coefficients",
            coefficients
        ]),
        "sink"
    );
}

/// A built-in set goes by its name, prints as the TOML a set of one's own copies (and that
/// copy gives the same answer), and a name that is neither a set nor a file is refused.
#[test]
fn a_built_in_set_goes_by_name_and_prints_as_a_file_to_copy() {
    let chute = ["--example", "chute-24deg", "--size-ratio", "3", "--json"];
    let by_name = stdout(&segforce(
        &[&chute[..], &["--coefficients", "jing2021"]].concat(),
    ));
    let default = stdout(&segforce(&chute));
    let copied = scratch("jing2021-copy.toml");
    std::fs::write(&copied, stdout(&segforce(&["--print-coefficients"]))).unwrap();
    let from_copy = stdout(&segforce(
        &[&chute[..], &["--coefficients", copied.to_str().unwrap()]].concat(),
    ));
    let force = |text: &str| -> f64 {
        serde_json::from_str::<serde_json::Value>(text).unwrap()["total"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(force(&by_name), force(&default));
    assert_eq!(force(&from_copy), force(&default));
    let stderr = rejected(&["--size-ratio", "2", "--coefficients", "jing2020"]);
    assert!(
        stderr.contains("jing2020: neither a built-in set (jing2021) nor a file"),
        "{stderr}"
    );
}

/// Beyond the size ratios the set was fitted over, the answer comes with a warning on
/// stderr (and in the JSON); within them, with none.
#[test]
fn a_size_ratio_beyond_the_fitted_ones_is_answered_with_a_warning() {
    let far = segforce(&["--example", "chute-24deg", "--size-ratio", "9", "--json"]);
    let stderr = String::from_utf8(far.stderr.clone()).unwrap();
    assert!(
        stderr.contains(
            "warning: R = 9 lies outside the size ratios the coefficients jing2021 \
             were fitted over (0.2 to 7)"
        ),
        "{stderr}"
    );
    let report: serde_json::Value = serde_json::from_str(&stdout(&far)).unwrap();
    assert_eq!(report["warnings"].as_array().unwrap().len(), 1);
    let near = segforce(&["--example", "chute-24deg", "--size-ratio", "2", "--json"]);
    assert!(
        near.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&near.stderr)
    );
    let sweep = segforce(&["--example", "chute-24deg", "--sweep-r", "5:9:1"]);
    let stderr = String::from_utf8(sweep.stderr).unwrap();
    assert!(
        stderr.contains("2 size ratios from R = 8 to 9 lie outside"),
        "{stderr}"
    );
}

#[test]
fn unknown_key_in_an_input_file_is_named() {
    let path = scratch("typo.toml");
    std::fs::write(&path, "size_ratio = 2.0\npresure = 1300.0\n").unwrap();
    let stderr = rejected(&["--input", path.to_str().unwrap()]);
    assert!(
        stderr.contains("unknown field `presure`") && stderr.contains("line 2"),
        "{stderr}"
    );
}

#[test]
fn usage_errors_exit_with_two() {
    let output = segforce(&[
        "--example",
        "chute-24deg",
        "--size-ratio",
        "2",
        "--sweep-r",
        "1:8:1",
    ]);
    assert_eq!(output.status.code(), Some(2));
    let output = segforce(&["--example", "no-such-flow", "--size-ratio", "2"]);
    assert_eq!(output.status.code(), Some(2));
}

/// Inputs beyond floating point (an absurd size ratio or pressure) give one line saying so,
/// not a panic, in the table and in a sweep.
#[test]
fn inputs_that_overflow_are_refused_not_a_panic() {
    for args in [
        ["--size-ratio", "1e308", "--pressure", "1000"],
        ["--size-ratio", "2", "--pressure", "1e308"],
    ] {
        let mut all = vec!["--example", "chute-24deg"];
        all.extend(args);
        let stderr = rejected(&all);
        assert!(
            stderr.contains("beyond the range of floating point"),
            "{stderr}"
        );
    }
    let stderr = rejected(&[
        "--example",
        "chute-24deg",
        "--pressure",
        "1e308",
        "--sweep-r",
        "1:3:1",
    ]);
    assert!(
        stderr.contains("beyond the range of floating point"),
        "{stderr}"
    );
}

/// A set with parameter covariances (as `segforce validate` writes segforce's refit) gives
/// the prediction the error they propagate, f_g's alone here: σ_F = σ_{f_g}(R) |F_g/f_g|, in
/// quadrature with none from the flow; the same set without them gives no error.
#[test]
fn a_set_with_covariances_gives_the_prediction_its_error() {
    let set = "[f_g]\nc1 = 1.43\nR1 = 0.92\nc2 = 3.55\nR2 = 2.94\n\
               [f_k]\nf_inf = 0.19\nR1 = 0.59\nc2 = 3.63\nR2 = 5.48\n";
    let with = scratch("with-covariance.toml");
    std::fs::write(
        &with,
        format!(
            "f_g_covariance = [[1e-4, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], \
             [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n{set}"
        ),
    )
    .unwrap();
    let without = scratch("without-covariance.toml");
    std::fs::write(&without, set).unwrap();
    let json = |path: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&stdout(&segforce(&[
            "--example",
            "chute-24deg",
            "--size-ratio",
            "3",
            "--json",
            "--coefficients",
            path.to_str().unwrap(),
        ])))
        .unwrap()
    };
    let (a, b) = (json(&with), json(&without));
    assert_eq!(a["total"], b["total"]);
    assert_eq!(b["stderr"].as_f64(), Some(0.0));
    // ∂f_g/∂c1 = −exp(−R/R1) (1 + c2 exp(−R/R2)), with σ_c1 = 0.01.
    let d_c1 = -(-3.0f64 / 0.92).exp() * (1.0 + 3.55 * (-3.0f64 / 2.94).exp());
    let expected = 0.01 * d_c1.abs() * a["gravity_scale"].as_f64().unwrap().abs();
    let got = a["coefficient_stderr"].as_f64().unwrap();
    assert!((got / expected - 1.0).abs() < 1e-9, "{got} vs {expected}");
    assert_eq!(a["stderr"].as_f64(), Some(got));
    assert_eq!(a["units"]["coefficient_stderr"], "N");
    // A covariance that is not one is refused, naming it.
    std::fs::write(
        &with,
        format!(
            "f_k_covariance = [[-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], \
             [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n{set}"
        ),
    )
    .unwrap();
    let stderr = rejected(&[
        "--example",
        "chute-24deg",
        "--size-ratio",
        "3",
        "--coefficients",
        with.to_str().unwrap(),
    ]);
    assert!(
        stderr.contains("f_k_covariance: must be a symmetric"),
        "{stderr}"
    );
}
