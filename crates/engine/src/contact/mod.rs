//! The contact law (docs/contact-law.md): a normal sub-model ([`NormalModel`]: LIGGGHTS
//! `model hertz`, the study's, or `model hooke`) and a tangential one (LIGGGHTS
//! `tangential history`, ξ advanced by a [`TangentialScheme`]), each declaring the contact
//! history it keeps; the force loop is compiled for each combination. Room for more
//! sub-models (rolling resistance, cohesion) sits beside them: a sub-model adds its force
//! and torque in [`contact_force`] and declares its history.
//!
//! Every expression below is written so that evaluating the pair as (i, j) and as (j, i)
//! gives forces that are exact negatives in floating point (only negation, commutative
//! sums and products), so the result does not depend on which side the list stores.

mod history;
mod lanes;
mod normal;
mod tangential;

pub use history::{Carry, ContactHistory, HistoryLayout, HISTORY_VALUES};
pub(crate) use lanes::{Lanes, Mask};
pub use normal::NormalModel;
pub(crate) use normal::{Hertz, Hooke, NormalForce, NormalInput};
pub use tangential::TangentialScheme;
pub(crate) use tangential::{Plain, Synchronized, TangentialForce};

#[cfg(test)]
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// A particle or wall material.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Material {
    /// Young's modulus Y [Pa]; `f64::INFINITY` makes a rigid body.
    pub youngs_modulus: f64,
    /// Poisson ratio ν [-].
    pub poisson_ratio: f64,
    /// Coefficient of restitution e [-] used when both bodies have this material.
    pub restitution: f64,
    /// Particle friction coefficient μ_p [-] used when both bodies have this material.
    pub friction: f64,
}

/// Mixed parameters of one pair of materials, precomputed once.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct PairParameters {
    /// Effective Young's modulus Y* [Pa].
    pub y_star: f64,
    /// Effective shear modulus G* [Pa].
    pub g_star: f64,
    /// Normal damping factor `-2 sqrt(5/6) β` [-], β = ln e / sqrt(ln² e + π²).
    pub damping_factor: f64,
    /// sqrt(S_t / S_n) = sqrt(4 G*/Y*), so γ_t = γ_n · this ratio.
    pub tangential_ratio: f64,
    /// Coulomb friction coefficient μ_p [-].
    pub friction: f64,
    /// Restitution e [-], kept for reports.
    pub restitution: f64,
    /// The Hooke law's damping constant 4 / (1 + (π / ln e)²) [-], so that
    /// γ_n = sqrt(this · m* k_n).
    pub hooke_damping: f64,
}

impl PairParameters {
    pub fn mix(a: &Material, b: &Material, restitution: f64, friction: f64) -> Self {
        let inv_y = (1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
            + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus;
        let inv_g = 2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus
            + 2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus;
        let y_star = 1.0 / inv_y;
        let g_star = 1.0 / inv_g;
        let ln_e = restitution.ln();
        let beta = ln_e / (ln_e * ln_e + std::f64::consts::PI * std::f64::consts::PI).sqrt();
        PairParameters {
            y_star,
            g_star,
            damping_factor: -2.0 * (5.0f64 / 6.0).sqrt() * beta,
            tangential_ratio: (4.0 * g_star / y_star).sqrt(),
            friction,
            restitution,
            hooke_damping: 4.0 / (1.0 + (std::f64::consts::PI / ln_e).powi(2)),
        }
    }
}

/// Materials and their pairwise parameters, with the normal law and the tangential scheme.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ContactModel {
    pub materials: Vec<Material>,
    /// Row-major `materials.len()²` table.
    pub pairs: Vec<PairParameters>,
    pub normal: NormalModel,
    pub scheme: TangentialScheme,
    /// LIGGGHTS `limitForce`: clamp the normal force at zero so that damping never pulls
    /// the spheres together at the end of a contact. Off by default, as in LIGGGHTS 3.8.
    pub limit_normal_force: bool,
}

impl ContactModel {
    /// Pairs of unlike materials take the mean restitution and friction unless
    /// [`ContactModel::set_pair`] says otherwise.
    pub fn new(materials: Vec<Material>, scheme: TangentialScheme) -> Self {
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in &materials {
            for b in &materials {
                let e = 0.5 * (a.restitution + b.restitution);
                let mu = 0.5 * (a.friction + b.friction);
                pairs.push(PairParameters::mix(a, b, e, mu));
            }
        }
        ContactModel {
            materials,
            pairs,
            normal: NormalModel::Hertz,
            scheme,
            limit_normal_force: false,
        }
    }

    /// The same model with another normal law.
    pub fn with_normal(self, normal: NormalModel) -> Self {
        ContactModel { normal, ..self }
    }

    /// Sets restitution and friction of the pair of materials (a, b), both orders.
    pub fn set_pair(&mut self, a: u8, b: u8, restitution: f64, friction: f64) {
        let n = self.materials.len();
        let (ma, mb) = (self.materials[a as usize], self.materials[b as usize]);
        let p = PairParameters::mix(&ma, &mb, restitution, friction);
        self.pairs[a as usize * n + b as usize] = p;
        self.pairs[b as usize * n + a as usize] = p;
    }

    #[inline(always)]
    pub fn pair(&self, a: u8, b: u8) -> &PairParameters {
        &self.pairs[self.pair_index(a, b)]
    }

    /// Index of the pair (a, b) in [`ContactModel::pairs`].
    #[inline(always)]
    pub fn pair_index(&self, a: u8, b: u8) -> usize {
        a as usize * self.materials.len() + b as usize
    }

    /// The parameters every pair shares, if all pairs are alike (one material, or walls
    /// of the bed's own material).
    pub fn uniform_pair(&self) -> Option<&PairParameters> {
        let first = self.pairs.first()?;
        self.pairs.iter().all(|p| p == first).then_some(first)
    }
}

/// The study's bed material (from the scenario's defaults), for the engine's own tests.
#[cfg(test)]
pub(crate) fn study_material() -> Material {
    use segforce_scenario::defaults::bed;
    Material {
        youngs_modulus: bed::YOUNGS_MODULUS,
        poisson_ratio: bed::POISSON_RATIO,
        restitution: bed::RESTITUTION,
        friction: bed::FRICTION,
    }
}

/// A three-vector per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LaneVec<const N: usize> {
    pub x: Lanes<N>,
    pub y: Lanes<N>,
    pub z: Lanes<N>,
}

impl<const N: usize> LaneVec<N> {
    #[inline(always)]
    fn dot(self, o: Self) -> Lanes<N> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        LaneVec {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    #[inline(always)]
    fn length_squared(self) -> Lanes<N> {
        self.dot(self)
    }

    #[inline(always)]
    fn scale(self, s: Lanes<N>) -> Self {
        LaneVec {
            x: s * self.x,
            y: s * self.y,
            z: s * self.z,
        }
    }

    #[inline(always)]
    fn select(mask: Mask<N>, t: Self, f: Self) -> Self {
        LaneVec {
            x: mask.select(t.x, f.x),
            y: mask.select(t.y, f.y),
            z: mask.select(t.z, f.z),
        }
    }

    /// The same vector in every lane.
    #[cfg(test)]
    pub fn splat(v: Vec3) -> Self {
        LaneVec {
            x: Lanes::splat(v.x),
            y: Lanes::splat(v.y),
            z: Lanes::splat(v.z),
        }
    }

    /// Lane `l` as a plain vector.
    #[cfg(test)]
    pub fn get(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
}

impl<const N: usize> std::ops::Add for LaneVec<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        LaneVec {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl<const N: usize> std::ops::Sub for LaneVec<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        LaneVec {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

/// Geometry and kinematics of `N` contacts, each seen from its particle i.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ContactInput<const N: usize> {
    /// x_i - x_j (minimum image) [m].
    pub r: LaneVec<N>,
    pub dist: Lanes<N>,
    pub radius_i: Lanes<N>,
    pub radius_j: Lanes<N>,
    /// 1/m_i + 1/m_j [1/kg].
    pub inv_mass_sum: Lanes<N>,
    /// v_i - v_j [m/s] (half-step velocities).
    pub v_rel: LaneVec<N>,
    pub omega_i: LaneVec<N>,
    pub omega_j: LaneVec<N>,
    /// The pair's friction coefficient μ_p [-].
    pub friction: Lanes<N>,
}

/// Force on i, and the torques on i and on j, `−c_i n × F_t` and `−c_j n × F_t` with the
/// lever arms c = r − δ/2 from each centre to the contact point.
pub(crate) struct ContactOutput<const N: usize> {
    pub force: LaneVec<N>,
    pub torque_i: LaneVec<N>,
    pub torque_j: LaneVec<N>,
}

/// Evaluates `L` contacts at once with normal sub-model `N` (its per-pair constants
/// in `pair`) and tangential scheme `T`, advancing their contact history in place, value
/// by value (the normal sub-model's values first, then the tangential displacement ξ: see
/// [`HistoryLayout`]). Branch-free: both sides of every choice are computed and one is kept per lane, so
/// the lanes are independent and each gives what a contact evaluated alone gives.
#[inline(always)]
pub(crate) fn contact_force<N: NormalForce, T: TangentialForce, const L: usize>(
    input: &ContactInput<L>,
    normal: &N,
    pair: &N::PairLanes<L>,
    limit_normal_force: bool,
    dt: f64,
    history: &mut [Lanes<L>; HISTORY_VALUES],
) -> ContactOutput<L> {
    const {
        HistoryLayout::of(N::HISTORY, T::HISTORY);
        assert!(T::HISTORY.len() == 3, "a tangential scheme keeps ξ");
    };
    let (normal_history, tangential_history) = history.split_at_mut(N::HISTORY.len());
    let half = Lanes::HALF;
    let inv_dist = Lanes::ONE / input.dist;
    let n = input.r.scale(inv_dist);
    let overlap = (input.radius_i + input.radius_j) - input.dist;
    let response = normal.respond(
        pair,
        &NormalInput {
            overlap,
            r_star: input.radius_i * input.radius_j / (input.radius_i + input.radius_j),
            m_star: Lanes::ONE / input.inv_mass_sum,
            v_n: input.v_rel.dot(n),
        },
        normal_history,
    );
    let f_n = if limit_normal_force {
        response.force.max(Lanes::ZERO)
    } else {
        response.force
    };

    // The contact point sits in the middle of the overlap (as in LIGGGHTS).
    let levers = (
        input.radius_i - half * overlap,
        input.radius_j - half * overlap,
    );
    let v_t = tangential::tangential_velocity(input, levers.0, levers.1, n);
    let xi = LaneVec {
        x: tangential_history[0],
        y: tangential_history[1],
        z: tangential_history[2],
    };
    let advanced = T::advance(input, levers, n, v_t, Lanes::splat(dt), xi);
    let (f_t, truncated) = tangential::coulomb_spring(
        advanced,
        v_t,
        response.k_t,
        response.gamma_t,
        f_n,
        input.friction,
    );
    tangential_history[..3].copy_from_slice(&[truncated.x, truncated.y, truncated.z]);
    let n_cross_f_t = n.cross(f_t);
    ContactOutput {
        force: n.scale(f_n) + f_t,
        torque_i: n_cross_f_t.scale(-levers.0),
        torque_j: n_cross_f_t.scale(-levers.1),
    }
}

/// Work to be done with the contact model's laws once they are chosen ([`ContactModel::
/// with_laws`]): the force loop, compiled for each pair of laws.
pub(crate) trait WithLaws {
    type Output;
    fn run<N: NormalForce, T: TangentialForce>(self, normal: N) -> Self::Output;
}

impl ContactModel {
    /// How this model's contact history is laid out and carried across a rebuild.
    pub fn history_layout(&self) -> HistoryLayout {
        struct Layout;
        impl WithLaws for Layout {
            type Output = HistoryLayout;
            fn run<N: NormalForce, T: TangentialForce>(self, _: N) -> HistoryLayout {
                HistoryLayout::of(N::HISTORY, T::HISTORY)
            }
        }
        self.with_laws(Layout)
    }

    /// Runs `work` with this model's normal and tangential laws as types.
    #[inline(always)]
    pub(crate) fn with_laws<W: WithLaws>(&self, work: W) -> W::Output {
        match (self.normal, self.scheme) {
            (NormalModel::Hertz, TangentialScheme::Plain) => work.run::<_, Plain>(Hertz),
            (NormalModel::Hertz, TangentialScheme::Synchronized) => {
                work.run::<_, Synchronized>(Hertz)
            }
            (
                NormalModel::Hooke {
                    characteristic_velocity,
                },
                scheme,
            ) => {
                let law = Hooke {
                    characteristic_velocity,
                };
                match scheme {
                    TangentialScheme::Plain => work.run::<_, Plain>(law),
                    TangentialScheme::Synchronized => work.run::<_, Synchronized>(law),
                }
            }
        }
    }
}

/// One lane group evaluated with `model`'s laws, chosen at run time, `xi` its tangential
/// displacements (the laws tested keep no other history): for tests that compare the
/// batched loop with contacts evaluated alone.
#[cfg(test)]
pub(crate) fn contact_force_of<const L: usize>(
    model: &ContactModel,
    pair: &PairParameters,
    input: &ContactInput<L>,
    dt: f64,
    xi: &mut LaneVec<L>,
) -> ContactOutput<L> {
    struct Alone<'a, const L: usize> {
        pair: &'a PairParameters,
        input: &'a ContactInput<L>,
        limit: bool,
        dt: f64,
        xi: &'a mut LaneVec<L>,
    }
    impl<const L: usize> WithLaws for Alone<'_, L> {
        type Output = ContactOutput<L>;
        fn run<N: NormalForce, T: TangentialForce>(self, normal: N) -> ContactOutput<L> {
            assert!(N::HISTORY.is_empty(), "ξ is all the history tested");
            let lanes = N::pair_lanes(|field| Lanes::splat(field(self.pair)));
            let xi = &mut *self.xi;
            let mut history = [xi.x, xi.y, xi.z];
            let out = contact_force::<N, T, L>(
                self.input,
                &normal,
                &lanes,
                self.limit,
                self.dt,
                &mut history,
            );
            *xi = LaneVec {
                x: history[0],
                y: history[1],
                z: history[2],
            };
            out
        }
    }
    model.with_laws(Alone {
        pair,
        input,
        limit: model.limit_normal_force,
        dt,
        xi,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tests' lane groups: four contacts.
    const LANES: usize = 4;
    type Lane = Lanes<LANES>;

    fn lanes(v: [f64; LANES]) -> Lane {
        Lane::from_array(v)
    }

    fn lane_vec(v: [Vec3; LANES]) -> LaneVec<LANES> {
        LaneVec {
            x: lanes(v.map(|v| v.x)),
            y: lanes(v.map(|v| v.y)),
            z: lanes(v.map(|v| v.z)),
        }
    }

    /// Lane 0 holds a pair seen as (i, j), lane 1 the same pair seen as (j, i), lanes 2 and 3
    /// other contacts (one sliding, one not touching the others' values).
    fn pair() -> PairParameters {
        PairParameters::mix(&study_material(), &study_material(), 0.8, 0.5)
    }

    /// Every law the force loop is compiled for.
    fn models() -> Vec<ContactModel> {
        let mut out = Vec::new();
        for normal in [
            NormalModel::Hertz,
            NormalModel::Hooke {
                characteristic_velocity: 0.5,
            },
        ] {
            for scheme in [TangentialScheme::Plain, TangentialScheme::Synchronized] {
                out.push(ContactModel::new(vec![study_material()], scheme).with_normal(normal));
            }
        }
        out
    }

    fn input(r: Vec3, v: Vec3, oi: Vec3, oj: Vec3) -> ContactInput<LANES> {
        let pair = pair();
        let (ri, rj) = (0.0025, 0.0027);
        let r_other = Vec3::new(0.0, 0.0, 0.0051);
        let rs = [r, -r, r_other, -r_other];
        let inv_mass_sum = 1.0 / 1.6e-4 + 1.0 / 2.1e-4;
        ContactInput {
            r: lane_vec(rs),
            dist: lanes(rs.map(|r| r.length())),
            radius_i: lanes([ri, rj, ri, ri]),
            radius_j: lanes([rj, ri, rj, rj]),
            inv_mass_sum: lanes([inv_mass_sum; LANES]),
            v_rel: lane_vec([v, -v, Vec3::new(3.0, 0.0, -0.1), Vec3::ZERO]),
            omega_i: lane_vec([oi, oj, Vec3::ZERO, oi]),
            omega_j: lane_vec([oj, oi, Vec3::ZERO, oj]),
            friction: lanes([pair.friction; LANES]),
        }
    }

    /// Which side of a pair the list stores must not matter: (i,j) and (j,i) give exact
    /// negatives, whatever the other lanes hold.
    #[test]
    fn pair_forces_are_exact_negatives() {
        let r = Vec3::new(0.00311, -0.0021, 0.0031);
        let v = Vec3::new(0.13, -0.07, 0.021);
        let (oi, oj) = (Vec3::new(3.0, -1.0, 7.0), Vec3::new(-2.0, 5.5, 0.3));
        for model in models() {
            let xi0 = Vec3::new(1e-6, 2e-6, -1e-6);
            let mut xi = lane_vec([xi0, -xi0, Vec3::ZERO, Vec3::ZERO]);
            for _ in 0..50 {
                let out = contact_force_of(&model, &pair(), &input(r, v, oi, oj), 1e-5, &mut xi);
                assert_eq!(out.force.get(0), -out.force.get(1));
                assert_eq!(out.torque_i.get(0), out.torque_j.get(1));
                assert_eq!(xi.get(0), -xi.get(1));
                assert!(out.force.get(0).length() > 0.0);
            }
        }
    }

    /// A lane's result does not depend on what the other lanes hold.
    #[test]
    fn lanes_are_independent() {
        let r = Vec3::new(0.00311, -0.0021, 0.0031);
        let v = Vec3::new(0.13, -0.07, 0.021);
        let (oi, oj) = (Vec3::new(3.0, -1.0, 7.0), Vec3::new(-2.0, 5.5, 0.3));
        let xi0 = Vec3::new(1e-6, 2e-6, -1e-6);
        let a_in = input(r, v, oi, oj);
        let mut b_in = a_in;
        b_in.r.z = lanes([r.z, -r.z, 1e300, f64::NAN]);
        b_in.dist = lanes([r.length(), r.length(), 0.0, f64::NAN]);
        for mut model in models() {
            model.limit_normal_force = true;
            let mut xa = lane_vec([xi0, -xi0, Vec3::ZERO, Vec3::ZERO]);
            let mut xb = xa;
            let a = contact_force_of(&model, &pair(), &a_in, 1e-5, &mut xa);
            let b = contact_force_of(&model, &pair(), &b_in, 1e-5, &mut xb);
            for l in 0..2 {
                assert_eq!(a.force.get(l), b.force.get(l));
                assert_eq!(xa.get(l), xb.get(l));
            }
        }
    }
    /// A touching pair turning as one rigid body about z at ω (no relative motion at the
    /// contact, v_t = 0): its tangential displacement must turn with it, keeping its
    /// length. The synchronized scheme does, to rounding; the plain scheme's projection
    /// shortens ξ each step, by an amount this test computes from the geometry, so it
    /// tells the two apart (a sphere resting in a groove does not: both leave it at rest).
    #[test]
    fn synchronized_scheme_turns_the_tangential_displacement_with_a_turning_pair() {
        let (radius, dist, omega, dt, steps): (f64, f64, f64, f64, u64) =
            (0.0025, 0.00499, 200.0, 1e-5, 5000);
        let xi_length = 1e-6;
        let pair = pair();
        let turned = |theta: f64| Vec3::new(theta.cos(), theta.sin(), 0.0);
        let spin = Vec3::new(0.0, 0.0, omega);
        let mass_sum = 2.0 / 1.6e-4;
        // The plain scheme, step by step: the projection keeps cos(ω dt) of |ξ|, and the
        // half-step velocity seen with the full-step normal adds ω d (cos(ω dt / 2) − 1) dt
        // along the tangent.
        let step_angle = omega * dt;
        let plain = (0..steps).fold(xi_length, |length, _| {
            length * step_angle.cos() + omega * dist * ((0.5 * step_angle).cos() - 1.0) * dt
        }) / xi_length;
        for (scheme, expected) in [
            (TangentialScheme::Synchronized, 1.0),
            (TangentialScheme::Plain, plain),
        ] {
            let model = ContactModel::new(vec![study_material()], scheme);
            let tangent = |theta: f64| Vec3::new(-theta.sin(), theta.cos(), 0.0);
            let mut xi = lane_vec([xi_length * tangent(0.0); LANES]);
            for step in 1..=steps {
                let theta = omega * dt * step as f64;
                let r = dist * turned(theta);
                // Velocities at the half step, as the force loop has them.
                let v_rel = spin.cross(dist * turned(theta - 0.5 * omega * dt));
                let input = ContactInput {
                    r: lane_vec([r; LANES]),
                    dist: Lane::splat(r.length()),
                    radius_i: Lane::splat(radius),
                    radius_j: Lane::splat(radius),
                    inv_mass_sum: Lane::splat(mass_sum),
                    v_rel: lane_vec([v_rel; LANES]),
                    omega_i: lane_vec([spin; LANES]),
                    omega_j: lane_vec([spin; LANES]),
                    friction: Lane::splat(pair.friction),
                };
                contact_force_of(&model, &pair, &input, dt, &mut xi);
            }
            let theta = omega * dt * steps as f64;
            let ratio = xi.get(0).length() / xi_length;
            let misalignment = xi.get(0).normalize().dot(tangent(theta));
            eprintln!("{scheme:?}: |ξ| / |ξ₀| = {ratio:.9} (expected {expected:.9}), ξ̂·t̂ = {misalignment:.9}");
            // The plain scheme loses 3.5 % here: within a thousandth of that.
            assert!(
                (ratio - expected).abs() < 3e-5,
                "{scheme:?}: |ξ| ratio {ratio}, expected {expected}"
            );
            assert!(
                misalignment > 1.0 - 1e-6,
                "{scheme:?}: ξ left the tangent ({misalignment})"
            );
        }
    }
}
