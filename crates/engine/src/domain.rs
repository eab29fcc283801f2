//! The simulation box and its periodic images.

use crate::Vec3;
use serde::{Deserialize, Serialize};

/// The simulation box: periodic along the flagged axes, bounded along the others.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Domain {
    /// Lower corner [m].
    pub lo: Vec3,
    /// Upper corner [m].
    pub hi: Vec3,
    /// Periodic in x, y, z.
    pub periodic: [bool; 3],
}

impl Domain {
    /// Minimum-image separation. Valid while the true separation is below half the box
    /// and positions are at most one box length outside it (they are wrapped at rebuilds).
    #[inline(always)]
    pub fn minimum_image(&self, r: Vec3) -> Vec3 {
        r + self.image_shift(self.image_code(r))
    }

    /// Which periodic image the minimum image of the raw separation `r` is, as an index into
    /// [`Domain::image_shifts`] (0: none): per periodic axis, none within half a box, +L
    /// below −L/2, −L above L/2. Between rebuilds positions are not wrapped, so a listed pair
    /// keeps the image it had at the build.
    #[inline(always)]
    pub fn image_code(&self, r: Vec3) -> u8 {
        let l = self.hi - self.lo;
        let mut code = 0;
        for (d, weight) in [1, 3, 9].into_iter().enumerate() {
            if self.periodic[d] {
                let half = 0.5 * l[d];
                if r[d] < -half {
                    code += weight;
                } else if r[d] > half {
                    code += 2 * weight;
                }
            }
        }
        code
    }

    /// The shift added to a raw separation of [`Domain::image_code`] `code`.
    #[inline(always)]
    fn image_shift(&self, code: u8) -> Vec3 {
        let l = self.hi - self.lo;
        let along = |d: usize, c: u8| [0.0, l[d], -l[d]][c as usize];
        Vec3::new(
            along(0, code % 3),
            along(1, code / 3 % 3),
            along(2, code / 9),
        )
    }

    /// [`Domain::image_shift`] of every code, for loops over many pairs.
    pub fn image_shifts(&self) -> [Vec3; 27] {
        std::array::from_fn(|code| self.image_shift(code as u8))
    }

    /// Wraps periodic coordinates into `[lo, hi)`, leaving those inside untouched (so that
    /// wrapping twice changes nothing, which restoring a checkpoint relies on).
    pub fn wrap_all(&self, positions: &mut [Vec3]) {
        let l = self.hi - self.lo;
        for x in positions {
            for d in 0..3 {
                if self.periodic[d] && !(x[d] >= self.lo[d] && x[d] < self.hi[d]) {
                    let rel = (x[d] - self.lo[d]).rem_euclid(l[d]);
                    // rem_euclid can round up to l for tiny negative inputs, and lo + rel up
                    // to hi: either is lo, so that the wrapped value lies in [lo, hi).
                    let wrapped = self.lo[d] + rel;
                    x[d] = if rel >= l[d] || wrapped >= self.hi[d] {
                        self.lo[d]
                    } else {
                        wrapped
                    };
                }
            }
        }
    }

    /// Whether a position lies outside a bounded (non-periodic) direction.
    pub fn outside(&self, x: Vec3) -> bool {
        (0..3).any(|d| !self.periodic[d] && (x[d] < self.lo[d] || x[d] > self.hi[d]))
    }
}
