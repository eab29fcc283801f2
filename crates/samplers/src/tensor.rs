//! The symmetric second-order tensors of the profiles (stress, velocity fluctuations).

use segforce_engine::Vec3;
use serde::{Deserialize, Serialize};

/// Component names of a [`SymmetricTensor`], in storage order.
pub const COMPONENTS: [&str; 6] = ["xx", "yy", "zz", "xy", "xz", "yz"];

/// A symmetric 3×3 tensor stored as its six components `[xx, yy, zz, xy, xz, yz]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SymmetricTensor(pub [f64; 6]);

impl SymmetricTensor {
    /// The symmetric part of the dyadic product, `½ (a ⊗ b + b ⊗ a)`.
    ///
    /// A contact's `r_ij ⊗ f_ij` is not symmetric where the tangential force has a moment;
    /// the profiles keep its symmetric part, which is what the averages converge to in a
    /// flow without couple stresses (torque balance of every particle on average).
    pub fn symmetric_outer(a: Vec3, b: Vec3) -> Self {
        SymmetricTensor([
            a.x * b.x,
            a.y * b.y,
            a.z * b.z,
            0.5 * (a.x * b.y + a.y * b.x),
            0.5 * (a.x * b.z + a.z * b.x),
            0.5 * (a.y * b.z + a.z * b.y),
        ])
    }

    pub fn xx(&self) -> f64 {
        self.0[0]
    }
    pub fn yy(&self) -> f64 {
        self.0[1]
    }
    pub fn zz(&self) -> f64 {
        self.0[2]
    }
    pub fn xy(&self) -> f64 {
        self.0[3]
    }
    pub fn xz(&self) -> f64 {
        self.0[4]
    }
    pub fn yz(&self) -> f64 {
        self.0[5]
    }
}

impl std::ops::AddAssign for SymmetricTensor {
    fn add_assign(&mut self, other: Self) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a += b;
        }
    }
}

impl std::ops::Add for SymmetricTensor {
    type Output = Self;
    fn add(mut self, other: Self) -> Self {
        self += other;
        self
    }
}

impl std::ops::Mul<SymmetricTensor> for f64 {
    type Output = SymmetricTensor;
    fn mul(self, t: SymmetricTensor) -> SymmetricTensor {
        SymmetricTensor(t.0.map(|c| self * c))
    }
}
