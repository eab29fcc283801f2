//! The study's parameters (Jing et al. 2021, §2), the one source of every default a scenario
//! takes when a key is left out; each flow's own defaults are in its file under `flow/`.
//! Other crates (the benchmark bed, the model's `Bed::STUDY`, the tests) take them from here.

/// `[bed]`: the bed particles and their material (paper §2.3).
pub mod bed {
    /// Mean diameter d [m].
    pub const DIAMETER: f64 = 0.005;
    /// The diameters a bed may have [m]: from fine powders to boulders. Outside, squares and
    /// cubes of d leave the range where the bed's geometry is computed exactly.
    pub const DIAMETER_RANGE: (f64, f64) = (1e-6, 10.0);
    /// Density ρ [kg/m³].
    pub const DENSITY: f64 = 2500.0;
    /// Diameters uniform in [(1 − p) d, (1 + p) d] [-].
    pub const POLYDISPERSITY: f64 = 0.1;
    /// Young's modulus Y [Pa].
    pub const YOUNGS_MODULUS: f64 = 5e7;
    /// The Young's moduli a scenario may give [Pa]: beyond the upper end the contact law's
    /// collision time underflows to nothing a time step can resolve.
    pub const YOUNGS_MODULUS_RANGE: (f64, f64) = (1.0, 1e15);
    /// Poisson ratio ν [-].
    pub const POISSON_RATIO: f64 = 0.4;
    /// Coefficient of restitution e [-].
    pub const RESTITUTION: f64 = 0.8;
    /// Particle friction coefficient μ_p [-].
    pub const FRICTION: f64 = 0.5;
}

/// `[domain]`: the box in bed diameters (paper §2.1).
pub mod domain {
    /// L_x / d [-].
    pub const LENGTH: f64 = 30.0;
    /// L_y / d [-].
    pub const WIDTH: f64 = 20.0;
    /// h / d [-].
    pub const DEPTH: f64 = 40.0;
}

/// `[lid]`: the top wall of a confined flow.
pub mod lid {
    /// M / A in bed layers: two layers of the bed at φ = 0.6, 2 d × 0.6 ρ [kg/m²].
    pub const MASS_LAYERS: f64 = 2.0;
    /// Once sheared the lid's damping is P₀ over this speed [m/s].
    pub const DAMPING_SPEED: f64 = 0.9;
}

/// `[intruder]` (paper §2.2).
pub mod intruder {
    /// R = d_i / d [-].
    pub const SIZE_RATIO: f64 = 2.0;
    /// R_ρ = ρ_i / ρ [-].
    pub const DENSITY_RATIO: f64 = 1.0;
    /// k [N/m].
    pub const SPRING_STIFFNESS: f64 = 100.0;
    /// z₀ / h [-] (a flow may choose another: the vertical silo's).
    pub const TETHER_HEIGHT: f64 = 0.5;
    /// Intruders in one bed [-].
    pub const COUNT: u64 = 1;
    /// Most intruders in one bed [-].
    pub const MAX_COUNT: u64 = 1000;
    /// Least surface separation of two intruders, in bed diameters (docs/intruders.md).
    pub const MIN_SEPARATION: f64 = 3.0;
}

/// `[time]` [s].
pub mod time {
    pub const TIME_STEP: f64 = 1e-5;
    pub const SETTLING: f64 = 0.7;
    pub const SHEAR_RAMP: f64 = 0.05;
    pub const TRANSIENT: f64 = 1.0;
    pub const AVERAGING: f64 = 2.0;
    /// With a target error and no `max_averaging`, the window may grow to this many times
    /// `averaging` [-].
    pub const MAX_AVERAGING_FACTOR: f64 = 10.0;
    /// A run to a target error checks its error this often, as a fraction of `averaging`
    /// [-].
    pub const TARGET_CHECK_FRACTION: f64 = 0.1;
    /// The most steps a run may take (settling, transient and averaging together): 1e9 steps
    /// of the study's bed are months of this machine.
    pub const MAX_STEPS: f64 = 1e9;
}

/// `[sampling]`.
pub mod sampling {
    /// Between intruder samples [s].
    pub const INTRUDER_INTERVAL: f64 = 1e-4;
    /// Between profile snapshots [s]: 1000 over the paper's 2 s (the stress of a bin
    /// decorrelates within a few collisions; fewer snapshots leave ∂p/∂z noisy).
    pub const PROFILE_INTERVAL: f64 = 0.002;
    /// Profile bin width / d [-].
    pub const BIN_WIDTH: f64 = 1.0;
    /// The profile bins span this many depths h from the bottom wall, so that a bed
    /// dilated by the shear stays inside them.
    pub const PROFILE_SPAN: f64 = 1.2;
    /// The fewest profile bins: the default smoothing's five-bin window.
    pub const MIN_BINS: usize = 5;
    /// The most profile bins, 100,000: every snapshot keeps all of them.
    pub const MAX_BINS: usize = 100_000;
    /// The fewest intruder samples the averaging window must hold for a mean and its error
    /// (four, the least the error estimate takes, and one for the rounding of the interval
    /// to whole steps).
    pub const MIN_INTRUDER_SAMPLES: f64 = 5.0;
    /// Between particle snapshots [s]: ten frames a simulated second, a series to watch in
    /// OVITO or ParaView (about 4.5 MB a frame for the paper's 27,000-particle bed).
    pub const SNAPSHOT_INTERVAL: f64 = 0.1;
    /// Between checkpoints, wall-clock [s].
    pub const CHECKPOINT_INTERVAL: f64 = 60.0;
    /// The shortest interval between checkpoints a scenario may ask for [s].
    pub const MIN_CHECKPOINT_INTERVAL: f64 = 1.0;
}

/// `[engine]`.
pub mod engine {
    /// Verlet skin / d [-].
    pub const SKIN: f64 = 0.2;
    /// Above this size ratio the synchronized tangential scheme is the default.
    pub const SYNCHRONIZED_ABOVE_SIZE_RATIO: f64 = 3.0;
    /// Largest overlap as a fraction of the smaller radius [-].
    pub const MAX_OVERLAP_FRACTION: f64 = 0.25;
    /// Largest Δt as a fraction of the Rayleigh time [-].
    pub const MAX_RAYLEIGH_FRACTION: f64 = 0.2;
}

/// The default seed of the random bed.
pub const SEED: u64 = 1;
