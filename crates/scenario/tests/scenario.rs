//! Good and bad scenario files: defaults, round trip, and one clear error per mistake.

use segforce_scenario::{parse, Flow, ScenarioError};

#[test]
fn a_minimal_file_gets_the_papers_defaults_and_round_trips() {
    let s = parse("version = 1\n").unwrap();
    assert_eq!(s.bed.diameter, 0.005);
    assert_eq!(s.bed.youngs_modulus, 5e7);
    assert_eq!(s.intruder.spring_stiffness, 100.0);
    assert!(matches!(s.flow, Flow::ControlledVelocity(f) if f.stabilizing_coefficient == 0.1));
    assert_eq!(parse(&s.to_toml()).unwrap(), s);
    for flow in ["wall-driven", "chute"] {
        let s = parse(&format!("version = 1\n[flow]\ntype = \"{flow}\"\n")).unwrap();
        assert_eq!(parse(&s.to_toml()).unwrap(), s, "{flow}");
    }
    let silo = parse("version = 1\n[flow]\ntype = \"wall-driven\"\nangle = 90\n").unwrap();
    assert_eq!(silo.intruder.tether_heights, vec![0.25]);
    assert_eq!(silo.flow.gravity()[2], 0.0);
}

fn error(text: &str) -> String {
    match parse(text) {
        Ok(s) => panic!("accepted: {s:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn each_mistake_names_the_field_and_the_reason() {
    let cases: &[(&str, &[&str])] = &[
        ("[bed]\ndiameter = 0.005\n", &["version", "missing"]),
        ("version = 2\n", &["version", "reads version 1"]),
        (
            "version = 1\n[time]\ntime_step = 1e-300\n",
            &["time.time_step", "steps", "a run may take"],
        ),
        (
            "version = 1\n[time]\nsettling = 1e12\n",
            &["time.time_step", "1000000000003 s", "a run may take"],
        ),
        (
            "version = 1\n[bed]\ndensity = \"heavy\"\n",
            &["`bed.density` (line 3)", "invalid type"],
        ),
        (
            "version = 1\n[bed]\ncolour = 3\n",
            &["`bed.colour` (line 3)", "unknown field"],
        ),
        (
            "version = 1\nflow = 1\n",
            &["`flow` (line 2)", "the table [flow]"],
        ),
        (
            "version = 1\n[intruder]\ntether_heights = [\n  0.3,\n  \"x\",\n]\n",
            &["`intruder.tether_heights` (line 5)", "invalid type"],
        ),
        (
            "version = 1\n[flow]\noverburden_pressure = -10\n",
            &["flow.overburden_pressure", "-10", "positive"],
        ),
        (
            "version = 1\n[intruder]\nsize_ratio = 0\n",
            &["intruder.size_ratio", "positive"],
        ),
        (
            "version = 1\n[flow]\nshear_rate = 0\n",
            &["flow.shear_rate", "positive"],
        ),
        (
            "version = 1\n[domain]\nwidth = 5\n",
            &["domain.width", "too thin"],
        ),
        (
            "version = 1\n[intruder]\nsize_ratio = 8\n[domain]\ndepth = 10\n",
            &["intruder.tether_height", "does not fit"],
        ),
        (
            "version = 1\n[flow]\ntype = \"chute\"\noverburden_pressure = 1000\n",
            &["flow.overburden_pressure", "free surface"],
        ),
        (
            "version = 1\n[flow]\ntype = \"wall-driven\"\nstabilizing_coefficient = 0.1\n",
            &["flow.stabilizing_coefficient", "top wall alone"],
        ),
        (
            "version = 1\n[flow]\nangle = 10\n",
            &["flow.angle", "g_x = 0"],
        ),
        (
            "version = 1\n[flow]\ntype = \"couette\"\n",
            &["flow.type", "couette"],
        ),
        (
            "version = 1\n[flow]\nprofile = \"power-law\"\n",
            &["flow.exponent", "needs"],
        ),
        (
            "version = 1\n[time]\ntime_step = -1e-5\n",
            &["time.time_step", "positive"],
        ),
        (
            "version = 1\n[sampling]\nprofile_interval = 5\n",
            &["sampling.profile_interval", "averaging window"],
        ),
        (
            "version = 1\n[engine]\ntangential_scheme = \"fast\"\n",
            &["engine.tangential_scheme", "fast"],
        ),
        (
            "version = 1\n[engine]\nnormal_model = \"hooke\"\n",
            &[
                "engine.normal_model",
                "needs engine.characteristic_velocity",
            ],
        ),
        (
            "version = 1\n[engine]\ncharacteristic_velocity = 1.0\n",
            &["engine.characteristic_velocity", "Hooke's"],
        ),
        (
            "version = 1\n[engine]\nnormal_model = \"hooke\"\ncharacteristic_velocity = -1\n",
            &["engine.characteristic_velocity", "positive"],
        ),
        (
            "version = 1\n[engine]\nnormal_model = \"jkr\"\n",
            &["engine.normal_model", "jkr", "`hertz` or `hooke`"],
        ),
    ];
    for (text, words) in cases {
        let message = error(text);
        assert!(!message.contains('\n'), "not one line: {message}");
        for w in *words {
            assert!(message.contains(w), "{text:?}: `{message}` lacks `{w}`");
        }
    }
}

/// Hertz is the default; Hooke with its impact speed reads and round-trips.
#[test]
fn the_normal_law_is_hertz_unless_hooke_is_asked_for() {
    use segforce_scenario::NormalModel;
    let hertz = parse("version = 1\n").unwrap();
    assert_eq!(hertz.engine.normal_model, NormalModel::Hertz);
    assert!(hertz.to_toml().contains("normal_model = \"hertz\""));
    let hooke =
        parse("version = 1\n[engine]\nnormal_model = \"hooke\"\ncharacteristic_velocity = 0.5\n")
            .unwrap();
    assert_eq!(
        hooke.engine.normal_model,
        NormalModel::Hooke {
            characteristic_velocity: 0.5
        }
    );
    assert_eq!(parse(&hooke.to_toml()).unwrap(), hooke);
}

#[test]
fn large_intruders_default_to_the_synchronized_scheme() {
    use segforce_scenario::TangentialScheme;
    assert_eq!(
        parse("version = 1\n").unwrap().engine.tangential_scheme,
        TangentialScheme::Plain
    );
    let big = parse("version = 1\n[intruder]\nsize_ratio = 4\n").unwrap();
    assert_eq!(big.engine.tangential_scheme, TangentialScheme::Synchronized);
}

#[test]
fn quick_keeps_the_intruder_fitting() {
    for r in [0.5, 2.0, 8.0] {
        let s = parse(&format!("version = 1\n[intruder]\nsize_ratio = {r}\n"))
            .unwrap()
            .quick();
        assert_eq!(
            parse(&s.to_toml()).map(|_| ()),
            Ok::<(), ScenarioError>(()),
            "R = {r}"
        );
    }
}

/// Several intruders sit on the x–y lattice of largest periodic spacing, each at its
/// height; the resolved form reads back to the same intruders.
#[test]
fn several_intruders_are_spread_in_x_and_y_and_round_trip() {
    let four = parse("version = 1\n[intruder]\ncount = 4\n").unwrap();
    let places = four.intruder.placements(30.0, 20.0);
    let sites: Vec<(f64, f64, f64)> = places.iter().map(|p| (p.x, p.y, p.tether_height)).collect();
    // 2 × 2 in a 30 d × 20 d box: spacing min(15, 10) = 10 d, the most any lattice gives.
    assert_eq!(
        sites,
        vec![
            (7.5, 5.0, 0.5),
            (22.5, 5.0, 0.5),
            (7.5, 15.0, 0.5),
            (22.5, 15.0, 0.5)
        ]
    );
    assert_eq!(
        four.intruder.closest_approach(four.domain),
        8.0,
        "10 d less R = 2"
    );
    assert_eq!(parse(&four.to_toml()).unwrap(), four);
    assert!(four.to_toml().contains("count = 4"));

    let heights = parse("version = 1\n[intruder]\ntether_heights = [0.3, 0.5, 0.7]\n").unwrap();
    let places = heights.intruder.placements(30.0, 20.0);
    // 3 × 1 (spacing 10 d, no empty site) rather than 2 × 2 (also 10 d, one empty).
    assert_eq!(
        places.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>(),
        vec![(5.0, 10.0), (15.0, 10.0), (25.0, 10.0)]
    );
    assert_eq!(
        places.iter().map(|p| p.tether_height).collect::<Vec<_>>(),
        vec![0.3, 0.5, 0.7]
    );
    assert_eq!(parse(&heights.to_toml()).unwrap(), heights);

    let one = parse("version = 1\n").unwrap();
    let middle = one.intruder.placements(15.0, 10.0);
    assert_eq!((middle[0].x, middle[0].y), (7.5, 5.0));
    assert_eq!(one.intruder.closest_approach(one.domain), f64::INFINITY);
    // Closer than the default separation is refused, unless the user lowers it.
    let close = "version = 1\n[domain]\nlength = 15\nwidth = 10\n[intruder]\ncount = 8\n";
    assert!(error(close).contains("come within 1.75 d"));
    assert!(parse(&format!("{close}min_separation = 1.5\n")).is_ok());
    // Four sit 3 d apart, the default's least separation.
    assert!(parse(&close.replace("count = 8", "count = 4")).is_ok());
}

/// `with_override` sets a dotted key to a TOML value, and the scenario's own checks judge
/// the result as they judge a file.
#[test]
fn an_override_sets_a_key_with_the_checks_of_the_file() {
    use segforce_scenario::with_override;
    let base = "version = 1\n[flow]\noverburden_pressure = 1000.0\n";
    let set = |key: &str, value: &str| with_override(base, key, value).and_then(|t| parse(&t));
    let s = set("flow.overburden_pressure", "2500").unwrap();
    assert_eq!(s.flow.overburden_pressure(), Some(2500.0));
    assert_eq!(set("seed", "9").unwrap().seed, 9);
    let tilted = set("intruder.tether_heights", "[0.3, 0.7]").unwrap();
    assert_eq!(tilted.intruder.tether_heights, vec![0.3, 0.7]);
    let chute = with_override(base, "flow.type", "chute").unwrap();
    let chute = with_override(&chute, "flow.overburden_pressure", "0").unwrap();
    assert!(parse(&chute)
        .unwrap_err()
        .to_string()
        .contains("overburden_pressure"));
    let negative = set("flow.overburden_pressure", "-5")
        .unwrap_err()
        .to_string();
    assert!(negative.contains("flow.overburden_pressure") && negative.contains("-5"));
    assert!(set("flow.overburdn_pressure", "5")
        .unwrap_err()
        .to_string()
        .contains("overburdn_pressure"));
    // A text put together from overrides is refused naming the key, not its own lines.
    let generated = |key: &str, value: &str| {
        with_override(base, key, value)
            .and_then(|t| segforce_scenario::parse_generated(&t))
            .unwrap_err()
            .to_string()
    };
    let typed = generated("flow.shear_rate", "\"x\"");
    assert!(
        typed.contains("`flow.shear_rate` = x: invalid type") && !typed.contains("line"),
        "{typed}"
    );
    let unknown = generated("flow.bogus", "1");
    assert!(
        unknown.contains("`flow.bogus` = 1: an unknown key") && !unknown.contains("line"),
        "{unknown}"
    );
    assert!(set("flow.", "5")
        .unwrap_err()
        .to_string()
        .contains("not a scenario key"));
    assert!(set("flow.overburden_pressure.x", "5").is_err_and(|e| e
        .to_string()
        .contains("`flow.overburden_pressure` is a value, not a table")));
}

/// A value of a megabyte given by mistake is quoted by its start and length, not echoed
/// back whole, whether the parser or a check refuses it (and `--set`'s value alike).
#[test]
fn a_huge_value_is_not_echoed_back() {
    let huge = "a".repeat(1 << 20);
    for text in [
        format!("version = 1\n[flow]\ntype = \"{huge}\"\n"),
        format!("version = 1\n[engine]\ntangential_scheme = \"{huge}\"\n"),
    ] {
        let message = error(&text);
        assert!(message.len() < 1000, "{} bytes", message.len());
        assert!(message.contains(" bytes)"), "{message}");
    }
    let set = segforce_scenario::with_override("version = 1\n", "seed", &huge)
        .map(|t| error(&t))
        .unwrap_or_else(|e| e.to_string());
    assert!(set.len() < 1000, "{} bytes", set.len());
    assert_eq!(segforce_scenario::shortened("short"), "short");
}

/// Every key a resolved scenario writes, of each flow and profile, has its unit listed.
#[test]
fn every_key_of_a_resolved_scenario_has_a_unit() {
    fn leaves(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (key, value) in table {
            let name = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            match value {
                toml::Value::Table(t) => leaves(t, &name, out),
                _ => out.push(name),
            }
        }
    }
    for flow in [
        "[flow]\ntype = \"controlled-velocity\"\nprofile = \"power-law\"\nexponent = 2\n",
        "[flow]\ntype = \"controlled-velocity\"\nprofile = \"exponential\"\nlength = 5\n",
        "[flow]\ntype = \"wall-driven\"\nangle = 30\n",
        "[flow]\ntype = \"chute\"\n",
        "[intruder]\ntether_heights = [0.3, 0.7]\n[time]\ntarget_error = 1e-3\n[engine]\nthreads = 2\n",
    ] {
        let scenario = parse(&format!("version = 1\n{flow}")).unwrap();
        let table: toml::Table = toml::from_str(&scenario.to_toml()).unwrap();
        let mut keys = Vec::new();
        leaves(&table, "", &mut keys);
        for key in keys {
            assert!(
                !segforce_scenario::unit_of(&key).is_empty(),
                "{key} has no unit in KEY_UNITS"
            );
        }
    }
}
