//! The Verlet list equals a brute-force all-pairs search, and the reference-flow rebuild
//! rule never lets a contact form between particles that are not listed.

mod common;
use common::*;
use proptest::prelude::*;
use segforce_engine::*;
use std::collections::BTreeSet;

/// Pairs (id_i, id_j) of the half list, in both orders.
fn listed_pairs(s: &System) -> BTreeSet<(u32, u32)> {
    let p = &s.particles;
    let mut set = BTreeSet::new();
    for i in 0..p.len() {
        for k in s.neighbors.offsets[i] as usize..s.neighbors.offsets[i + 1] as usize {
            let (j, _) = s.neighbors.entry(k);
            assert!(i < j, "half list stores j > i");
            assert!(set.insert((p.id[i], p.id[j])), "pair listed twice");
            assert!(
                set.insert((p.id[j], p.id[i])),
                "pair listed from both sides"
            );
        }
    }
    set
}

/// All pairs within `extra` of contact (not both frozen), by brute force over periodic images.
fn brute_force_pairs(s: &System, extra: f64) -> BTreeSet<(u32, u32)> {
    let p = &s.particles;
    let l = s.domain.hi - s.domain.lo;
    let mut set = BTreeSet::new();
    for i in 0..p.len() {
        for j in 0..p.len() {
            if i == j || (!p.is_free(i) && !p.is_free(j)) {
                continue;
            }
            // A pair with a sphere larger than the bulk's is listed out to a skin widened by
            // its contact distance over the bulk's.
            let contact = p.radius[i] + p.radius[j];
            let bulk = s.neighbors.bulk_contact_distance;
            let cut = contact + extra * (contact / bulk).max(1.0);
            let mut best = f64::INFINITY;
            for ix in -1..=1 {
                for iy in -1..=1 {
                    for iz in -1..=1 {
                        let image = Vec3::new(ix as f64, iy as f64, iz as f64) * l;
                        let ok = (0..3).all(|d| s.domain.periodic[d] || image[d] == 0.0);
                        if ok {
                            best = best.min((p.position[i] - p.position[j] - image).length());
                        }
                    }
                }
            }
            if best < cut {
                set.insert((p.id[i], p.id[j]));
            }
        }
    }
    set
}

/// A coordinate in [lo, hi): often right at a face, otherwise uniform.
fn coordinate(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(lo),
        1 => (0.0..0.3f64).prop_map(move |t| hi - t * 1e-3 * (hi - lo) - 1e-12),
        1 => (0.0..1e-3f64).prop_map(move |t| lo + t * (hi - lo)),
        4 => (0.0..1.0f64).prop_map(move |t| lo + t * (hi - lo)),
    ]
}

#[derive(Debug, Clone)]
struct Config {
    side: [f64; 3],
    periodic_z: bool,
    spheres: Vec<(f64, f64, f64, f64, bool)>,
    intruder: Option<(f64, f64, f64, f64)>,
}

fn config() -> impl Strategy<Value = Config> {
    (4.0..9.0f64, 4.0..9.0f64, 4.0..9.0f64, any::<bool>()).prop_flat_map(
        |(sx, sy, sz, periodic_z)| {
            let side = [sx * D, sy * D, sz * D];
            let sphere = (
                coordinate(0.0, side[0]),
                coordinate(0.0, side[1]),
                coordinate(0.0, side[2]),
                0.45 * D..0.55 * D,
                prop::bool::weighted(0.2),
            );
            // R = 1.6 (not binned, searched for directly) or R = 0.3 (binned with the bed).
            let intruder = (
                coordinate(0.0, side[0]),
                coordinate(0.0, side[1]),
                coordinate(0.0, side[2]),
                prop_oneof![Just(0.8 * D), Just(0.15 * D)],
            );
            (
                prop::collection::vec(sphere, 2..120),
                proptest::option::of(intruder),
            )
                .prop_map(move |(spheres, intruder)| Config {
                    side,
                    periodic_z,
                    spheres,
                    intruder,
                })
        },
    )
}

fn build(c: &Config) -> System {
    let mut p = Particles::default();
    for &(x, y, z, r, frozen) in &c.spheres {
        let at = Vec3::new(x, y, z);
        if frozen {
            p.add_frozen(at, r, 2500.0, 0, 0);
        } else {
            p.add_sphere(at, r, 2500.0, 0);
        }
    }
    if let Some((x, y, z, r)) = c.intruder {
        p.add_sphere(Vec3::new(x, y, z), r, 2500.0, 0);
    }
    let domain = Domain {
        lo: Vec3::ZERO,
        hi: Vec3::new(c.side[0], c.side[1], c.side[2]),
        periodic: [true, true, c.periodic_z],
    };
    let model = ContactModel::new(vec![study_material()], TangentialScheme::Plain);
    let settings = NeighborSettings {
        skin: 0.3 * D,
        ..Default::default()
    };
    System::new(
        p,
        vec![RigidBody::default()],
        domain,
        model,
        Vec3::ZERO,
        1e-5,
        settings,
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
    #[test]
    fn verlet_list_equals_brute_force(c in config()) {
        let mut s = build(&c);
        s.setup(&mut NoForcing);
        let skin = s.neighbor_settings.skin;
        // The bulk: every bed sphere, and the intruder only where it is not larger.
        let bed = c.spheres.iter().map(|sphere| sphere.3);
        let radii: Vec<f64> = match c.intruder {
            Some((.., r)) if r < 0.45 * D => bed.chain([r]).collect(),
            _ => bed.collect(),
        };
        let mut sorted = radii.clone();
        sorted.sort_by(|a, b| b.total_cmp(a));
        prop_assert_eq!(s.neighbors.bulk_contact_distance, sorted[0] + sorted[1]);
        prop_assert_eq!(listed_pairs(&s), brute_force_pairs(&s, skin));
    }
}

/// A sheared bed between walls, with the list rebuilt by the reference-flow rule: at every
/// step every touching pair must be in the list, also across a change of the reference
/// half-way, and the rule must rebuild far less often than the textbook half-skin rule would.
#[test]
fn reference_flow_rule_never_misses_a_contact() {
    let shear_rate = 30.0;
    let mut s = bed(&BedSpec {
        nx: 8,
        ny: 8,
        layers: 10,
        top: true,
        pressure: 1000.0,
        wall_speed: 0.0,
        gravity: 9.81,
        seed: 4,
    });
    // Impose the shear as initial velocities u = γ̇ z and move the top wall with it.
    let top_z = s.particles.position.iter().map(|x| x.z).fold(0.0, f64::max);
    s.bodies[1].velocity.x = shear_rate * top_z;
    for i in 0..s.particles.len() {
        if s.particles.is_free(i) {
            s.particles.velocity[i].x = shear_rate * s.particles.position[i].z;
        }
    }
    s.neighbor_settings.reference_flow =
        Some(ReferenceFlow::sample(0.0, top_z, 50, |z| shear_rate * z));
    let mut max_speed: f64 = 0.0;
    for step in 0..3_000 {
        if step == 1_500 {
            // A new reference (here a poorer one) applies from the next build on; the list
            // in use keeps the rule of the flow it was built with.
            s.set_reference_flow(Some(ReferenceFlow::sample(0.0, top_z, 50, |z| {
                0.5 * shear_rate * z
            })));
        }
        s.step(&mut NoForcing).unwrap();
        max_speed = max_speed.max(
            s.particles
                .velocity
                .iter()
                .map(|v| v.length())
                .fold(0.0, f64::max),
        );
        // A contact missed by the list would stay missed for many steps: sample every 10th.
        if !s.step.is_multiple_of(10) {
            continue;
        }
        let touching = brute_force_pairs(&s, 0.0);
        let listed = listed_pairs(&s);
        let missing: Vec<_> = touching.difference(&listed).collect();
        assert!(
            missing.is_empty(),
            "step {}: touching pairs not listed: {missing:?}",
            s.step
        );
    }
    // Half-skin rule: a rebuild each skin / (2 v_max dt) steps at best.
    let textbook = 3_000.0 / (s.neighbor_settings.skin / (2.0 * max_speed * s.dt));
    eprintln!(
        "{} rebuilds with the reference flow; the half-skin rule needs at least {textbook:.0}",
        s.neighbors.builds
    );
    assert!((s.neighbors.builds as f64) < 0.5 * textbook);
}
