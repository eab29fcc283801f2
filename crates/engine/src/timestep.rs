//! Time-step limits: the collision time of the contact model's normal law and the Rayleigh
//! time (docs/contact-law.md §7).

use crate::contact::{ContactModel, PairParameters};
use crate::error::EngineError;
use crate::system::{Guards, System};
use serde::Serialize;

/// Hertz collision time of a normal impact at relative speed `v` [m/s]:
/// `t_c = 2.868 (m*² / (R* Y*² v))^{1/5}` [s].
pub fn hertz_collision_time(m_star: f64, r_star: f64, y_star: f64, v: f64) -> f64 {
    2.868 * (m_star * m_star / (r_star * y_star * y_star * v)).powf(0.2)
}

/// Rayleigh time of a sphere: `T_R = π r sqrt(ρ/G) / (0.1631 ν + 0.8766)`, G = Y / (2(1+ν)) [s].
pub fn rayleigh_time(radius: f64, density: f64, youngs_modulus: f64, poisson_ratio: f64) -> f64 {
    let shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio));
    std::f64::consts::PI * radius * (density / shear_modulus).sqrt()
        / (0.1631 * poisson_ratio + 0.8766)
}

/// The step's limits for the free sphere that limits it most, for the log.
#[derive(Clone, Debug, Serialize)]
pub struct TimeStepReport {
    pub dt: f64,
    /// Collision time of two such spheres at the characteristic speed, under the contact
    /// model's normal law [s].
    pub collision_time: f64,
    /// That law's name.
    pub law: &'static str,
    /// Rayleigh time of the sphere [s].
    pub rayleigh_time: f64,
    /// Characteristic impact speed used for the collision time [m/s].
    pub characteristic_speed: f64,
}

impl TimeStepReport {
    /// The larger step the guards allow [s].
    pub fn limit(&self, guards: &Guards) -> f64 {
        (guards.max_collision_fraction * self.collision_time)
            .min(guards.max_rayleigh_fraction * self.rayleigh_time)
    }
}

impl std::fmt::Display for TimeStepReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "dt = {:.3e} s; {} collision time {:.3e} s at {} m/s (t_c/dt = {:.1}); Rayleigh time {:.3e} s (dt/T_R = {:.3})",
            self.dt,
            self.law,
            self.collision_time,
            self.characteristic_speed,
            self.collision_time / self.dt,
            self.rayleigh_time,
            self.dt / self.rayleigh_time
        )
    }
}

impl TimeStepReport {
    /// The limits of step `dt` for two spheres of `radius` [m] and `mass` [kg], of
    /// `contact`'s `material`, meeting at `characteristic_speed` [m/s].
    pub fn for_spheres(
        contact: &ContactModel,
        material: u8,
        radius: f64,
        mass: f64,
        dt: f64,
        characteristic_speed: f64,
    ) -> TimeStepReport {
        let properties = contact.materials[material as usize];
        let density = mass / (4.0 / 3.0 * std::f64::consts::PI * radius.powi(3));
        let pair: &PairParameters = contact.pair(material, material);
        TimeStepReport {
            dt,
            collision_time: contact.normal.collision_time(
                pair,
                0.5 * radius,
                0.5 * mass,
                characteristic_speed,
            ),
            law: contact.normal.name(),
            rayleigh_time: rayleigh_time(
                radius,
                density,
                properties.youngs_modulus,
                properties.poisson_ratio,
            ),
            characteristic_speed,
        }
    }

    /// Refuses a step beyond the guards' fractions of either time, naming the limit.
    pub fn checked(self, guards: &Guards) -> Result<TimeStepReport, EngineError> {
        let limit = self.limit(guards);
        if self.dt > limit {
            return Err(EngineError::TimeStepTooLarge {
                dt: self.dt,
                limit,
                what: format!(
                    "at most {} of the collision time {:.3e} s and {} of the Rayleigh time {:.3e} s",
                    guards.max_collision_fraction,
                    self.collision_time,
                    guards.max_rayleigh_fraction,
                    self.rayleigh_time
                ),
            });
        }
        Ok(self)
    }
}

impl System {
    /// Computes both times for each free particle and refuses a step beyond the guards'
    /// fractions of either for the one that limits it most (the smallest, unless densities
    /// differ), naming the limit.
    pub fn check_time_step(
        &self,
        characteristic_speed: f64,
    ) -> Result<TimeStepReport, EngineError> {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.is_free(i))
            .map(|i| {
                TimeStepReport::for_spheres(
                    &self.contact,
                    p.material[i],
                    p.radius[i],
                    p.mass[i],
                    self.dt,
                    characteristic_speed,
                )
            })
            .min_by(|a, b| a.limit(&self.guards).total_cmp(&b.limit(&self.guards)))
            .ok_or_else(|| EngineError::Invalid("no free particles".into()))?
            .checked(&self.guards)
    }
}
