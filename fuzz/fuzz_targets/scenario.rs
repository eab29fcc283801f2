//! The scenario parser on any text: it returns a scenario or an error, never panics; a
//! scenario it accepts has a cost estimate, and its resolved form reads back to itself.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scenario) = segforce_scenario::parse(text) {
        let cost = segforce_run::cost(&scenario);
        assert!(cost.particles >= 0.0 && cost.memory >= 0.0 && cost.output >= 0.0);
        let again = segforce_scenario::parse(&scenario.to_toml()).expect("resolved form parses");
        assert_eq!(again, scenario, "resolved form reads back to itself");
    }
});
