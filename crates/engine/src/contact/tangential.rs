//! Tangential sub-models: a spring-dashpot on the tangential displacement ξ with Coulomb
//! truncation (LIGGGHTS `tangential history`), ξ advanced by one of two schemes
//! (docs/contact-law.md §4).

use super::{Carry, ContactInput, LaneVec, Lanes};
use serde::{Deserialize, Serialize};

/// How the tangential displacement ξ is advanced.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub enum TangentialScheme {
    /// LIGGGHTS: full-step normal, half-step velocities; ξ projected onto the tangent plane.
    #[default]
    Plain,
    /// Vyas et al. 2025 (LAMMPS `synchronized_verlet`): ξ advanced in the half-step
    /// tangent plane, then rotated into the full-step plane.
    Synchronized,
}

/// A scheme for ξ in the hot loop, chosen statically.
pub(crate) trait TangentialForce: Copy + Send + Sync {
    /// The contact history kept per contact: ξ's three components, seen from i (from j
    /// they are the negatives).
    const HISTORY: &'static [Carry] = &[Carry::Negate; 3];
    /// ξ advanced over `dt` for the full-step normal `n`, with the tangential velocity
    /// `v_t` at the contact point for that normal and the lever arms from each centre.
    fn advance<const L: usize>(
        input: &ContactInput<L>,
        levers: (Lanes<L>, Lanes<L>),
        n: LaneVec<L>,
        v_t: LaneVec<L>,
        dt: Lanes<L>,
        xi: LaneVec<L>,
    ) -> LaneVec<L>;
}

/// [`TangentialScheme::Plain`] in the hot loop.
#[derive(Clone, Copy)]
pub(crate) struct Plain;

/// [`TangentialScheme::Synchronized`] in the hot loop.
#[derive(Clone, Copy)]
pub(crate) struct Synchronized;

impl TangentialForce for Plain {
    #[inline(always)]
    fn advance<const L: usize>(
        _: &ContactInput<L>,
        _: (Lanes<L>, Lanes<L>),
        n: LaneVec<L>,
        v_t: LaneVec<L>,
        dt: Lanes<L>,
        xi: LaneVec<L>,
    ) -> LaneVec<L> {
        // LIGGGHTS projects ξ onto the new tangent plane (its length shrinks by O(Δn²)).
        xi - n.scale(xi.dot(n)) + v_t.scale(dt)
    }
}

impl TangentialForce for Synchronized {
    #[inline(always)]
    fn advance<const L: usize>(
        input: &ContactInput<L>,
        (lever_i, lever_j): (Lanes<L>, Lanes<L>),
        n: LaneVec<L>,
        _: LaneVec<L>,
        dt: Lanes<L>,
        xi: LaneVec<L>,
    ) -> LaneVec<L> {
        let r_half = input.r - input.v_rel.scale(Lanes::HALF * dt);
        let n_half = r_half.scale(Lanes::ONE / r_half.length_squared().sqrt());
        let v_t_half = tangential_velocity(input, lever_i, lever_j, n_half);
        rotate_into_plane(rotate_into_plane(xi, n_half) + v_t_half.scale(dt), n)
    }
}

/// Tangential relative velocity of i's surface to j's at the contact point for the
/// normal `n`, with lever arms `lever_i`, `lever_j` from the centres.
#[inline(always)]
pub(crate) fn tangential_velocity<const L: usize>(
    input: &ContactInput<L>,
    lever_i: Lanes<L>,
    lever_j: Lanes<L>,
    n: LaneVec<L>,
) -> LaneVec<L> {
    let v_n = n.scale(input.v_rel.dot(n));
    let spin = (input.omega_i.scale(lever_i) + input.omega_j.scale(lever_j)).cross(n);
    input.v_rel - v_n - spin
}

/// Rotates ξ into the plane normal to `n`, keeping its length (ξ = 0 stays 0).
#[inline(always)]
fn rotate_into_plane<const L: usize>(xi: LaneVec<L>, n: LaneVec<L>) -> LaneVec<L> {
    let len2 = xi.length_squared();
    let projected = xi - n.scale(xi.dot(n));
    let p2 = projected.length_squared();
    let scale = p2
        .simd_gt(Lanes::ZERO)
        .select((len2 / p2).sqrt(), Lanes::ONE);
    projected.scale(scale)
}

/// The spring-dashpot force −k_t ξ − γ_t v_t, or, where it exceeds the Coulomb limit
/// μ |F_n|, the spring force truncated to the limit with ξ shortened to match (no
/// damping while sliding). Returns the force and the new ξ.
#[inline(always)]
pub(crate) fn coulomb_spring<const L: usize>(
    xi: LaneVec<L>,
    v_t: LaneVec<L>,
    k_t: Lanes<L>,
    gamma_t: Lanes<L>,
    normal_force: Lanes<L>,
    friction: Lanes<L>,
) -> (LaneVec<L>, LaneVec<L>) {
    let spring = xi.scale(-k_t);
    let limit = friction * normal_force.abs();
    let spring2 = spring.length_squared();
    let sliding = spring2.simd_gt(limit * limit);
    let scale = limit / spring2.sqrt();
    (
        LaneVec::select(sliding, spring.scale(scale), spring - v_t.scale(gamma_t)),
        LaneVec::select(sliding, xi.scale(scale), xi),
    )
}
