//! The golden regression tier: a few tiny runs, one per flow, and the benchmark bed, whose
//! outputs are hashed and compared with `tests/golden/hashes.json`. Any change of
//! trajectory (a reordered sum, a new default) shows here as a changed hash; a change that
//! is intended is recorded by regenerating the file with `scripts/bless-golden` (which runs
//! this test with `SEGFORCE_BLESS=1`) and committing it, with the reason in the message.
//! Same scenario, seed and build: same bytes, on any thread count.

mod common;
use common::run;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

/// A tiny bed of each flow: 8 d × 6 d × 12 d, phases of a few hundredths of a second.
const SCENARIOS: &[(&str, &str)] = &[
    (
        "controlled-velocity",
        "[flow]\ntype = \"controlled-velocity\"\nnormalized_curvature = 2\ngravity = 9.81\n",
    ),
    (
        "wall-driven-inclined",
        "[flow]\ntype = \"wall-driven\"\nangle = 20\n",
    ),
    ("chute", "[flow]\ntype = \"chute\"\n"),
];

const COMMON: &str = "version = 1\nseed = 7\n\
    [domain]\nlength = 8\nwidth = 6\ndepth = 12\n\
    [time]\nsettling = 0.25\nshear_ramp = 0.01\ntransient = 0.02\naveraging = 0.04\n\
    [sampling]\nprofile_interval = 0.004\nsnapshot_interval = 0\n";

/// Files of a finished run whose bytes are compared.
const OUTPUTS: &[&str] = &[
    "summary.json",
    "intruder.csv",
    "global.csv",
    "profiles_raw.csv",
    "profiles.csv",
];

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn run_hashes(flow: &str) -> BTreeMap<String, String> {
    let f = run(&format!("{COMMON}{flow}"));
    OUTPUTS
        .iter()
        .map(|file| {
            let bytes = std::fs::read(f.run.root().join(file)).unwrap();
            (file.to_string(), hex(&bytes))
        })
        .collect()
}

/// The benchmark tile after a short preparation and 200 steps at full shear: every
/// particle's position and velocity, bit for bit.
fn bench_hash() -> BTreeMap<String, String> {
    let mut bed = segforce_flows::bench::prepared_tile(3_000, 1).unwrap();
    bed.system.run(200, &mut bed.forcing).unwrap();
    let p = &bed.system.particles;
    let mut bytes = Vec::new();
    for i in 0..p.len() {
        bytes.extend_from_slice(&p.id[i].to_le_bytes());
        for v in [p.position[i], p.velocity[i], p.angular_velocity[i]] {
            for c in v.to_array() {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    BTreeMap::from([("state".to_string(), hex(&bytes))])
}

#[test]
fn outputs_match_the_golden_hashes() {
    let mut hashes: BTreeMap<String, BTreeMap<String, String>> = SCENARIOS
        .iter()
        .map(|(name, flow)| (name.to_string(), run_hashes(flow)))
        .collect();
    hashes.insert("bench-tile".into(), bench_hash());
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hashes.json");
    if std::env::var_os("SEGFORCE_BLESS").is_some() {
        let text = serde_json::to_string_pretty(&hashes).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; write it with scripts/bless-golden",
            path.display()
        )
    });
    let golden: BTreeMap<String, BTreeMap<String, String>> = serde_json::from_str(&text).unwrap();
    let mut changed = Vec::new();
    for (case, files) in &hashes {
        for (file, hash) in files {
            if golden.get(case).and_then(|g| g.get(file)) != Some(hash) {
                changed.push(format!("{case}/{file}"));
            }
        }
    }
    assert!(
        changed.is_empty() && golden.len() == hashes.len(),
        "outputs changed: {changed:?}. If the change of trajectory is intended, regenerate \
         with scripts/bless-golden and commit tests/golden/hashes.json saying why"
    );
}
