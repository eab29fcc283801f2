//! The contact law: LIGGGHTS `gran model hertz tangential history` (SPEC §2).
//!
//! Every expression below is written so that evaluating the pair as (i, j) and as (j, i)
//! gives forces that are exact negatives in floating point (only negation, commutative
//! sums and products), so the result does not depend on which side the list stores.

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
        &self.pairs[a as usize * self.materials.len() + b as usize]
    }
}

/// Geometry and kinematics of one contact seen from particle i.
pub(crate) struct ContactInput {
    /// x_i - x_j (minimum image) [m].
    pub r: Vec3,
    pub dist: f64,
    pub radius_i: f64,
    pub radius_j: f64,
    /// 1/m_i + 1/m_j [1/kg].
    pub inv_mass_sum: f64,
    /// v_i - v_j [m/s] (half-step velocities).
    pub v_rel: Vec3,
    pub omega_i: Vec3,
    pub omega_j: Vec3,
}

/// Force on i, and the torques on i and on j, `−c_i n × F_t` and `−c_j n × F_t` with the
/// lever arms c = r − δ/2 from each centre to the contact point.
pub(crate) struct ContactOutput {
    pub force: Vec3,
    pub torque_i: Vec3,
    pub torque_j: Vec3,
}

/// Normal unit vector, or its half-step counterpart, and the tangential relative velocity
/// of i's surface to j's at the contact point for the normal `n`.
#[inline(always)]
fn tangential_velocity(input: &ContactInput, lever_i: f64, lever_j: f64, n: Vec3) -> Vec3 {
    let v_n = input.v_rel.dot(n) * n;
    let spin = (lever_i * input.omega_i + lever_j * input.omega_j).cross(n);
    input.v_rel - v_n - spin
}

/// Rotates ξ into the plane normal to `n`, keeping its length.
#[inline(always)]
fn rotate_into_plane(xi: Vec3, n: Vec3) -> Vec3 {
    let len2 = xi.length_squared();
    if len2 == 0.0 {
        return xi;
    }
    let projected = xi - xi.dot(n) * n;
    let p2 = projected.length_squared();
    if p2 == 0.0 {
        return projected;
    }
    projected * (len2 / p2).sqrt()
}

/// Evaluates one contact, advancing the tangential displacement `xi` in place.
#[inline(always)]
pub(crate) fn hertz_history(
    input: &ContactInput,
    pair: &PairParameters,
    scheme: TangentialScheme,
    limit_normal_force: bool,
    dt: f64,
    xi: &mut Vec3,
) -> ContactOutput {
    let inv_dist = 1.0 / input.dist;
    let n = input.r * inv_dist;
    let overlap = (input.radius_i + input.radius_j) - input.dist;
    let r_star = input.radius_i * input.radius_j / (input.radius_i + input.radius_j);
    let m_star = 1.0 / input.inv_mass_sum;
    let sqrt_rd = (r_star * overlap).sqrt();
    // S_n = 2 Y* sqrt(R* δ), k_n = 4/3 Y* sqrt(R* δ), k_t = S_t = 8 G* sqrt(R* δ).
    let s_n = 2.0 * pair.y_star * sqrt_rd;
    let k_n = (4.0 / 3.0) * pair.y_star * sqrt_rd;
    let k_t = 8.0 * pair.g_star * sqrt_rd;
    let gamma_n = pair.damping_factor * (s_n * m_star).sqrt();
    let gamma_t = gamma_n * pair.tangential_ratio;

    let v_n = input.v_rel.dot(n);
    let f_n = k_n * overlap - gamma_n * v_n;
    let f_n = if limit_normal_force {
        f_n.max(0.0)
    } else {
        f_n
    };

    // The contact point sits in the middle of the overlap (as in LIGGGHTS).
    let (lever_i, lever_j) = (
        input.radius_i - 0.5 * overlap,
        input.radius_j - 0.5 * overlap,
    );
    let v_t = tangential_velocity(input, lever_i, lever_j, n);
    *xi = match scheme {
        // LIGGGHTS projects ξ onto the new tangent plane (its length shrinks by O(Δn²)).
        TangentialScheme::Plain => *xi - xi.dot(n) * n + dt * v_t,
        TangentialScheme::Synchronized => {
            let r_half = input.r - (0.5 * dt) * input.v_rel;
            let n_half = r_half * (1.0 / r_half.length());
            let v_t_half = tangential_velocity(input, lever_i, lever_j, n_half);
            rotate_into_plane(rotate_into_plane(*xi, n_half) + dt * v_t_half, n)
        }
    };
    let spring = -k_t * *xi;
    let limit = pair.friction * f_n.abs();
    let spring2 = spring.length_squared();
    let f_t = if spring2 > limit * limit {
        // Sliding: ξ truncated to the Coulomb limit, no tangential damping.
        let scale = limit / spring2.sqrt();
        *xi *= scale;
        spring * scale
    } else {
        spring - gamma_t * v_t
    };
    ContactOutput {
        force: f_n * n + f_t,
        torque_i: -lever_i * n.cross(f_t),
        torque_j: -lever_j * n.cross(f_t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(r: Vec3, v_rel: Vec3, oi: Vec3, oj: Vec3) -> ContactInput {
        ContactInput {
            r,
            dist: r.length(),
            radius_i: 0.0025,
            radius_j: 0.0027,
            inv_mass_sum: 1.0 / 1.6e-4 + 1.0 / 2.1e-4,
            v_rel,
            omega_i: oi,
            omega_j: oj,
        }
    }

    /// Which side of a pair the list stores must not matter: (i,j) and (j,i) give exact negatives.
    #[test]
    fn pair_forces_are_exact_negatives() {
        let pair = PairParameters::mix(&Material::STUDY, &Material::STUDY, 0.8, 0.5);
        let r = Vec3::new(0.00311, -0.0021, 0.0031);
        let v = Vec3::new(0.13, -0.07, 0.021);
        let (oi, oj) = (Vec3::new(3.0, -1.0, 7.0), Vec3::new(-2.0, 5.5, 0.3));
        for scheme in [TangentialScheme::Plain, TangentialScheme::Synchronized] {
            let mut xi_ij = Vec3::new(1e-6, 2e-6, -1e-6);
            let mut xi_ji = -xi_ij;
            for _ in 0..50 {
                let a = hertz_history(&input(r, v, oi, oj), &pair, scheme, false, 1e-5, &mut xi_ij);
                let mut b_in = input(-r, -v, oj, oi);
                std::mem::swap(&mut b_in.radius_i, &mut b_in.radius_j);
                let b = hertz_history(&b_in, &pair, scheme, false, 1e-5, &mut xi_ji);
                assert_eq!(a.force, -b.force);
                assert_eq!(xi_ij, -xi_ji);
            }
        }
    }
}
