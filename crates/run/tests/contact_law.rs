//! The scenario's normal contact law reaches the engine: Hertz by default, Hooke with its
//! characteristic impact speed when the scenario asks for it.

use segforce_engine::NormalModel;
use segforce_run as runner;

fn normal_model_of(engine: &str) -> NormalModel {
    let text = format!(
        "version = 1\nseed = 7\n[domain]\nlength = 8\nwidth = 6\ndepth = 12\n[engine]\n{engine}"
    );
    let scenario = segforce_scenario::parse(&text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (_, system, _, _lock) = runner::start(
        &scenario,
        &dir.path().join("run"),
        &runner::Limits::for_this_machine(),
    )
    .unwrap();
    system.contact.normal
}

#[test]
fn the_scenarios_normal_law_is_the_engines() {
    assert_eq!(normal_model_of(""), NormalModel::Hertz);
    assert_eq!(
        normal_model_of("normal_model = \"hooke\"\ncharacteristic_velocity = 0.5\n"),
        NormalModel::Hooke {
            characteristic_velocity: 0.5
        }
    );
}
