//! The contact law: LIGGGHTS `gran model hertz tangential history` (SPEC §2).
//!
//! Every expression below is written so that evaluating the pair as (i, j) and as (j, i)
//! gives forces that are exact negatives in floating point (only negation, commutative
//! sums and products), so the result does not depend on which side the list stores.

#[cfg(test)]
use crate::Vec3;
use serde::{Deserialize, Serialize};
use wide::{f64x4, CmpGt};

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

impl Material {
    /// The study's bed material (paper §2.3): Y = 5e7 Pa, ν = 0.4, e = 0.8, μ_p = 0.5.
    pub const STUDY: Material = Material {
        youngs_modulus: 5e7,
        poisson_ratio: 0.4,
        restitution: 0.8,
        friction: 0.5,
    };
}

/// How the tangential displacement ξ is advanced (SPEC §2, "Known pitfall").
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub enum TangentialScheme {
    /// LIGGGHTS: full-step normal, half-step velocities; ξ projected onto the tangent plane.
    #[default]
    Plain,
    /// Vyas et al. 2025 (LAMMPS `synchronized_verlet`): ξ advanced in the half-step
    /// tangent plane, then rotated into the full-step plane.
    Synchronized,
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
        }
    }
}

/// Materials and their pairwise parameters, with the tangential scheme.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ContactModel {
    pub materials: Vec<Material>,
    /// Row-major `materials.len()²` table.
    pub pairs: Vec<PairParameters>,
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
            scheme,
            limit_normal_force: false,
        }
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

/// Lanes of the contact kernel: one SIMD vector of contacts evaluated side by side.
pub(crate) type Lane = f64x4;
/// Contacts per [`Lane`].
pub(crate) const LANES: usize = 4;

/// A three-vector per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LaneVec {
    pub x: Lane,
    pub y: Lane,
    pub z: Lane,
}

impl LaneVec {
    #[inline(always)]
    fn dot(self, o: LaneVec) -> Lane {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    fn cross(self, o: LaneVec) -> LaneVec {
        LaneVec {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    #[inline(always)]
    fn length_squared(self) -> Lane {
        self.dot(self)
    }

    #[inline(always)]
    fn scale(self, s: Lane) -> LaneVec {
        LaneVec {
            x: s * self.x,
            y: s * self.y,
            z: s * self.z,
        }
    }

    #[inline(always)]
    fn select(mask: Lane, t: LaneVec, f: LaneVec) -> LaneVec {
        LaneVec {
            x: mask.blend(t.x, f.x),
            y: mask.blend(t.y, f.y),
            z: mask.blend(t.z, f.z),
        }
    }

    /// Lane `l` as a plain vector.
    #[cfg(test)]
    pub fn get(&self, l: usize) -> Vec3 {
        Vec3::new(
            self.x.as_array_ref()[l],
            self.y.as_array_ref()[l],
            self.z.as_array_ref()[l],
        )
    }
}

impl std::ops::Add for LaneVec {
    type Output = LaneVec;
    #[inline(always)]
    fn add(self, o: LaneVec) -> LaneVec {
        LaneVec {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl std::ops::Sub for LaneVec {
    type Output = LaneVec;
    #[inline(always)]
    fn sub(self, o: LaneVec) -> LaneVec {
        LaneVec {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

/// Geometry and kinematics of [`LANES`] contacts, each seen from its particle i.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ContactInput {
    /// x_i - x_j (minimum image) [m].
    pub r: LaneVec,
    pub dist: Lane,
    pub radius_i: Lane,
    pub radius_j: Lane,
    /// 1/m_i + 1/m_j [1/kg].
    pub inv_mass_sum: Lane,
    /// v_i - v_j [m/s] (half-step velocities).
    pub v_rel: LaneVec,
    pub omega_i: LaneVec,
    pub omega_j: LaneVec,
    /// The pair's [`PairParameters`], lane by lane.
    pub y_star: Lane,
    pub g_star: Lane,
    pub damping_factor: Lane,
    pub tangential_ratio: Lane,
    pub friction: Lane,
}

/// Force on i, and the torques on i and on j, `−c_i n × F_t` and `−c_j n × F_t` with the
/// lever arms c = r − δ/2 from each centre to the contact point.
pub(crate) struct ContactOutput {
    pub force: LaneVec,
    pub torque_i: LaneVec,
    pub torque_j: LaneVec,
}

/// Normal unit vector, or its half-step counterpart, and the tangential relative velocity
/// of i's surface to j's at the contact point for the normal `n`.
#[inline(always)]
fn tangential_velocity(input: &ContactInput, lever_i: Lane, lever_j: Lane, n: LaneVec) -> LaneVec {
    let v_n = n.scale(input.v_rel.dot(n));
    let spin = (input.omega_i.scale(lever_i) + input.omega_j.scale(lever_j)).cross(n);
    input.v_rel - v_n - spin
}

/// Rotates ξ into the plane normal to `n`, keeping its length (ξ = 0 stays 0).
#[inline(always)]
fn rotate_into_plane(xi: LaneVec, n: LaneVec) -> LaneVec {
    let len2 = xi.length_squared();
    let projected = xi - n.scale(xi.dot(n));
    let p2 = projected.length_squared();
    let scale = p2.cmp_gt(Lane::ZERO).blend((len2 / p2).sqrt(), Lane::ONE);
    projected.scale(scale)
}

/// Evaluates [`LANES`] contacts at once, advancing their tangential displacements `xi` in
/// place. Branch-free: both sides of every choice are computed and one is kept per lane, so
/// the lanes are independent and each gives what a contact evaluated alone gives.
#[inline(always)]
pub(crate) fn hertz_history(
    input: &ContactInput,
    scheme: TangentialScheme,
    limit_normal_force: bool,
    dt: f64,
    xi: &mut LaneVec,
) -> ContactOutput {
    let half = Lane::HALF;
    let inv_dist = Lane::ONE / input.dist;
    let n = input.r.scale(inv_dist);
    let overlap = (input.radius_i + input.radius_j) - input.dist;
    let r_star = input.radius_i * input.radius_j / (input.radius_i + input.radius_j);
    let m_star = Lane::ONE / input.inv_mass_sum;
    let sqrt_rd = (r_star * overlap).sqrt();
    // S_n = 2 Y* sqrt(R* δ), k_n = 4/3 Y* sqrt(R* δ), k_t = S_t = 8 G* sqrt(R* δ).
    let s_n = Lane::splat(2.0) * input.y_star * sqrt_rd;
    let k_n = Lane::splat(4.0 / 3.0) * input.y_star * sqrt_rd;
    let k_t = Lane::splat(8.0) * input.g_star * sqrt_rd;
    let gamma_n = input.damping_factor * (s_n * m_star).sqrt();
    let gamma_t = gamma_n * input.tangential_ratio;

    let v_n = input.v_rel.dot(n);
    let f_n = k_n * overlap - gamma_n * v_n;
    let f_n = if limit_normal_force {
        f_n.max(Lane::ZERO)
    } else {
        f_n
    };

    // The contact point sits in the middle of the overlap (as in LIGGGHTS).
    let (lever_i, lever_j) = (
        input.radius_i - half * overlap,
        input.radius_j - half * overlap,
    );
    let v_t = tangential_velocity(input, lever_i, lever_j, n);
    let dt = Lane::splat(dt);
    *xi = match scheme {
        // LIGGGHTS projects ξ onto the new tangent plane (its length shrinks by O(Δn²)).
        TangentialScheme::Plain => *xi - n.scale(xi.dot(n)) + v_t.scale(dt),
        TangentialScheme::Synchronized => {
            let r_half = input.r - input.v_rel.scale(half * dt);
            let n_half = r_half.scale(Lane::ONE / r_half.length_squared().sqrt());
            let v_t_half = tangential_velocity(input, lever_i, lever_j, n_half);
            rotate_into_plane(rotate_into_plane(*xi, n_half) + v_t_half.scale(dt), n)
        }
    };
    let spring = xi.scale(-k_t);
    let limit = input.friction * f_n.abs();
    let spring2 = spring.length_squared();
    // Sliding: ξ truncated to the Coulomb limit, no tangential damping.
    let sliding = spring2.cmp_gt(limit * limit);
    let scale = limit / spring2.sqrt();
    *xi = LaneVec::select(sliding, xi.scale(scale), *xi);
    let f_t = LaneVec::select(sliding, spring.scale(scale), spring - v_t.scale(gamma_t));
    let n_cross_f_t = n.cross(f_t);
    ContactOutput {
        force: n.scale(f_n) + f_t,
        torque_i: n_cross_f_t.scale(-lever_i),
        torque_j: n_cross_f_t.scale(-lever_j),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lanes(v: [f64; LANES]) -> Lane {
        Lane::new(v)
    }

    fn lane_vec(v: [Vec3; LANES]) -> LaneVec {
        LaneVec {
            x: lanes(v.map(|v| v.x)),
            y: lanes(v.map(|v| v.y)),
            z: lanes(v.map(|v| v.z)),
        }
    }

    /// Lane 0 holds a pair seen as (i, j), lane 1 the same pair seen as (j, i), lanes 2 and 3
    /// other contacts (one sliding, one not touching the others' values).
    fn input(r: Vec3, v: Vec3, oi: Vec3, oj: Vec3) -> ContactInput {
        let pair = PairParameters::mix(&Material::STUDY, &Material::STUDY, 0.8, 0.5);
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
            y_star: lanes([pair.y_star; LANES]),
            g_star: lanes([pair.g_star; LANES]),
            damping_factor: lanes([pair.damping_factor; LANES]),
            tangential_ratio: lanes([pair.tangential_ratio; LANES]),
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
        for scheme in [TangentialScheme::Plain, TangentialScheme::Synchronized] {
            let xi0 = Vec3::new(1e-6, 2e-6, -1e-6);
            let mut xi = lane_vec([xi0, -xi0, Vec3::ZERO, Vec3::ZERO]);
            for _ in 0..50 {
                let out = hertz_history(&input(r, v, oi, oj), scheme, false, 1e-5, &mut xi);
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
        let mut xa = lane_vec([xi0, -xi0, Vec3::ZERO, Vec3::ZERO]);
        let mut xb = xa;
        let a = hertz_history(&a_in, TangentialScheme::Plain, true, 1e-5, &mut xa);
        let b = hertz_history(&b_in, TangentialScheme::Plain, true, 1e-5, &mut xb);
        for l in 0..2 {
            assert_eq!(a.force.get(l), b.force.get(l));
            assert_eq!(xa.get(l), xb.get(l));
        }
    }
}
