//! Normal sub-models: the normal force of a contact, and the stiffness and damping it lends
//! the tangential sub-model (docs/contact-law.md §2–§3).

use super::{Carry, Lanes, PairParameters};
use serde::{Deserialize, Serialize};

/// Which normal law the contacts follow; the force loop is compiled for each.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub enum NormalModel {
    /// LIGGGHTS `model hertz`: k_n = 4/3 Y* sqrt(R* δ), the study's law.
    #[default]
    Hertz,
    /// LIGGGHTS `model hooke`: a linear spring whose stiffness is set by the Hertz
    /// stiffness at a characteristic impact speed V, k_n = 16/15 sqrt(R*) Y*
    /// (15 m* V² / (16 sqrt(R*) Y*))^{1/5}, with a constant restitution e.
    Hooke {
        /// V [m/s] (LIGGGHTS `characteristicVelocity`).
        characteristic_velocity: f64,
    },
}

/// What a normal sub-model gives one lane of contacts.
pub(crate) struct NormalResponse<const L: usize> {
    /// Normal force on i along n [N] (positive repulsive).
    pub force: Lanes<L>,
    /// Tangential spring stiffness k_t [N/m] and damping γ_t [kg/s].
    pub k_t: Lanes<L>,
    pub gamma_t: Lanes<L>,
}

/// Geometry and kinematics of a lane of contacts, as a normal sub-model needs them.
pub(crate) struct NormalInput<const L: usize> {
    /// δ = r_i + r_j − |r| [m].
    pub overlap: Lanes<L>,
    /// R* = r_i r_j / (r_i + r_j) [m] and m* = 1 / (1/m_i + 1/m_j) [kg].
    pub r_star: Lanes<L>,
    pub m_star: Lanes<L>,
    /// Normal relative velocity (v_i − v_j)·n [m/s].
    pub v_n: Lanes<L>,
}

/// A normal sub-model in the hot loop, chosen statically.
pub(crate) trait NormalForce: Copy + Send + Sync {
    /// The contact history this sub-model keeps, one rule per value (none for these
    /// laws; a hysteretic or cohesive law would keep e.g. the largest overlap,
    /// [`Carry::Keep`]). [`NormalForce::respond`] gets these values, lane by lane.
    const HISTORY: &'static [Carry];
    /// The per-pair constants it reads, lane by lane.
    type PairLanes<const L: usize>: Copy;
    fn pair_lanes<const L: usize>(
        pair: impl Fn(fn(&PairParameters) -> f64) -> Lanes<L>,
    ) -> Self::PairLanes<L>;
    fn respond<const L: usize>(
        &self,
        pair: &Self::PairLanes<L>,
        input: &NormalInput<L>,
        history: &mut [Lanes<L>],
    ) -> NormalResponse<L>;
}

/// [`NormalModel::Hertz`] in the hot loop.
#[derive(Clone, Copy)]
pub(crate) struct Hertz;

#[derive(Clone, Copy)]
pub(crate) struct HertzLanes<const L: usize> {
    y_star: Lanes<L>,
    g_star: Lanes<L>,
    damping_factor: Lanes<L>,
    tangential_ratio: Lanes<L>,
}

impl NormalForce for Hertz {
    const HISTORY: &'static [Carry] = &[];
    type PairLanes<const L: usize> = HertzLanes<L>;

    #[inline(always)]
    fn pair_lanes<const L: usize>(
        pair: impl Fn(fn(&PairParameters) -> f64) -> Lanes<L>,
    ) -> HertzLanes<L> {
        HertzLanes {
            y_star: pair(|p| p.y_star),
            g_star: pair(|p| p.g_star),
            damping_factor: pair(|p| p.damping_factor),
            tangential_ratio: pair(|p| p.tangential_ratio),
        }
    }

    #[inline(always)]
    fn respond<const L: usize>(
        &self,
        pair: &HertzLanes<L>,
        input: &NormalInput<L>,
        _: &mut [Lanes<L>],
    ) -> NormalResponse<L> {
        let sqrt_rd = (input.r_star * input.overlap).sqrt();
        // S_n = 2 Y* sqrt(R* δ), k_n = 4/3 Y* sqrt(R* δ), k_t = S_t = 8 G* sqrt(R* δ).
        let s_n = Lanes::splat(2.0) * pair.y_star * sqrt_rd;
        let k_n = Lanes::splat(4.0 / 3.0) * pair.y_star * sqrt_rd;
        let k_t = Lanes::splat(8.0) * pair.g_star * sqrt_rd;
        let gamma_n = pair.damping_factor * (s_n * input.m_star).sqrt();
        NormalResponse {
            force: k_n * input.overlap - gamma_n * input.v_n,
            k_t,
            gamma_t: gamma_n * pair.tangential_ratio,
        }
    }
}

/// [`NormalModel::Hooke`] in the hot loop.
#[derive(Clone, Copy)]
pub(crate) struct Hooke {
    pub characteristic_velocity: f64,
}

#[derive(Clone, Copy)]
pub(crate) struct HookeLanes<const L: usize> {
    y_star: Lanes<L>,
    hooke_damping: Lanes<L>,
}

impl Hooke {
    /// k_n [N/m] of one contact.
    #[inline(always)]
    fn stiffness(&self, y_star: f64, r_star: f64, m_star: f64) -> f64 {
        let v = self.characteristic_velocity;
        let root = r_star.sqrt();
        16.0 / 15.0 * root * y_star * (15.0 * m_star * v * v / (16.0 * root * y_star)).powf(0.2)
    }
}

impl NormalForce for Hooke {
    const HISTORY: &'static [Carry] = &[];
    type PairLanes<const L: usize> = HookeLanes<L>;

    #[inline(always)]
    fn pair_lanes<const L: usize>(
        pair: impl Fn(fn(&PairParameters) -> f64) -> Lanes<L>,
    ) -> HookeLanes<L> {
        HookeLanes {
            y_star: pair(|p| p.y_star),
            hooke_damping: pair(|p| p.hooke_damping),
        }
    }

    #[inline(always)]
    fn respond<const L: usize>(
        &self,
        pair: &HookeLanes<L>,
        input: &NormalInput<L>,
        _: &mut [Lanes<L>],
    ) -> NormalResponse<L> {
        let (y, r, m) = (
            pair.y_star.to_array(),
            input.r_star.to_array(),
            input.m_star.to_array(),
        );
        let k_n = Lanes::from_array(std::array::from_fn(|l| self.stiffness(y[l], r[l], m[l])));
        // γ_n = sqrt(4 m* k_n / (1 + (π / ln e)²)); LIGGGHTS damps the tangent alike.
        let gamma_n = (pair.hooke_damping * input.m_star * k_n).sqrt();
        NormalResponse {
            force: k_n * input.overlap - gamma_n * input.v_n,
            k_t: k_n,
            gamma_t: gamma_n,
        }
    }
}

impl NormalModel {
    /// Elastic energy stored in the normal spring of one contact of overlap δ > 0 [J]:
    /// Hertz 8/15 Y* sqrt(R*) δ^{5/2}, Hooke ½ k_n δ².
    pub fn elastic_energy(
        &self,
        pair: &PairParameters,
        r_star: f64,
        m_star: f64,
        overlap: f64,
    ) -> f64 {
        match *self {
            NormalModel::Hertz => 8.0 / 15.0 * pair.y_star * r_star.sqrt() * overlap.powf(2.5),
            NormalModel::Hooke {
                characteristic_velocity,
            } => {
                let k_n = Hooke {
                    characteristic_velocity,
                }
                .stiffness(pair.y_star, r_star, m_star);
                0.5 * k_n * overlap * overlap
            }
        }
    }

    /// Duration of a head-on collision at relative speed `v` [m/s] [s]: Hertz
    /// 2.868 (m*² / (R* Y*² v))^{1/5} (undamped), Hooke π / ω_d with
    /// ω_d² = k_n/m* − (γ_n / 2m*)² (independent of v).
    pub fn collision_time(&self, pair: &PairParameters, r_star: f64, m_star: f64, v: f64) -> f64 {
        match *self {
            NormalModel::Hertz => crate::hertz_collision_time(m_star, r_star, pair.y_star, v),
            NormalModel::Hooke {
                characteristic_velocity,
            } => {
                let k_n = Hooke {
                    characteristic_velocity,
                }
                .stiffness(pair.y_star, r_star, m_star);
                let gamma_n = (pair.hooke_damping * m_star * k_n).sqrt();
                let half_rate = gamma_n / (2.0 * m_star);
                std::f64::consts::PI / (k_n / m_star - half_rate * half_rate).sqrt()
            }
        }
    }

    /// The law's name, for logs.
    pub fn name(&self) -> &'static str {
        match self {
            NormalModel::Hertz => "Hertz",
            NormalModel::Hooke { .. } => "Hooke",
        }
    }
}
