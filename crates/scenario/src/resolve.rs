//! The resolved scenario: every default filled in, every value checked.

use crate::raw::*;
use crate::ScenarioError;
use serde::Serialize;

/// The bed material (paper §2.3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BedMaterial {
    /// d [m].
    pub diameter: f64,
    /// ρ [kg/m³].
    pub density: f64,
    /// p: diameters uniform in [(1 − p) d, (1 + p) d].
    pub polydispersity: f64,
    /// Y [Pa].
    pub youngs_modulus: f64,
    /// ν [-].
    pub poisson_ratio: f64,
    /// e [-].
    pub restitution: f64,
    /// μ_p [-].
    pub friction: f64,
}

/// Shape of the imposed velocity profile of a controlled-velocity flow.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum ProfileShape {
    /// Eq. (2.1).
    Quadratic,
    Linear,
    /// u ∝ zⁿ.
    PowerLaw {
        exponent: f64,
    },
    /// u ∝ e^{z/λ} − 1, λ in bed diameters.
    Exponential {
        length: f64,
    },
}

/// The flow configuration (SPEC §3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Flow {
    /// Imposed u(z) by a stabilizing force on every particle; gravity along −z only.
    ControlledVelocity {
        /// P₀ [Pa].
        overburden_pressure: f64,
        /// γ̇₀ [1/s].
        shear_rate: f64,
        /// C₀ h / γ̇₀ [-].
        normalized_curvature: f64,
        profile: ProfileShape,
        /// A [N s/m].
        stabilizing_coefficient: f64,
        /// g [m/s²], along −z.
        gravity: f64,
    },
    /// Top wall at u₀ = γ̇₀ h holding P₀; gravity tilted by θ in the xz-plane.
    WallDriven {
        overburden_pressure: f64,
        shear_rate: f64,
        gravity: f64,
        angle: f64,
    },
    /// Free surface on a rough base inclined by θ.
    Chute { gravity: f64, angle: f64 },
}

impl Flow {
    pub fn name(&self) -> &'static str {
        match self {
            Flow::ControlledVelocity { .. } => "controlled-velocity",
            Flow::WallDriven { .. } => "wall-driven",
            Flow::Chute { .. } => "chute",
        }
    }

    /// Whether a top wall closes the bed.
    pub fn has_top_wall(&self) -> bool {
        !matches!(self, Flow::Chute { .. })
    }

    /// Gravity vector g = (g sin θ, 0, −g cos θ) [m/s²].
    pub fn gravity(&self) -> [f64; 3] {
        let (g, angle) = match *self {
            Flow::ControlledVelocity { gravity, .. } => (gravity, 0.0),
            Flow::WallDriven { gravity, angle, .. } | Flow::Chute { gravity, angle } => {
                (gravity, angle)
            }
        };
        let theta = angle.to_radians();
        // cos 90° is 6e-17, not 0: a vertical silo must have g_z = 0 exactly.
        let cos = if angle == 90.0 { 0.0 } else { theta.cos() };
        [g * theta.sin(), 0.0, -g * cos]
    }

    /// P₀ [Pa] of a confined flow.
    pub fn overburden_pressure(&self) -> Option<f64> {
        match *self {
            Flow::ControlledVelocity {
                overburden_pressure,
                ..
            }
            | Flow::WallDriven {
                overburden_pressure,
                ..
            } => Some(overburden_pressure),
            Flow::Chute { .. } => None,
        }
    }
}

/// The lid's z-dynamics per unit area (confined flows).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LidSpec {
    /// M / A [kg/m²].
    pub mass: f64,
    /// c / A once sheared [Pa s/m].
    pub damping: f64,
}

/// The intruder and its tether.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IntruderSpec {
    /// R [-].
    pub size_ratio: f64,
    /// R_ρ [-].
    pub density_ratio: f64,
    /// k [N/m].
    pub spring_stiffness: f64,
    /// z₀ / h [-].
    pub tether_height: f64,
}

/// Time step and phase durations [s].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Durations {
    pub time_step: f64,
    pub settling: f64,
    pub shear_ramp: f64,
    pub transient: f64,
    pub averaging: f64,
}

/// Sampling intervals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sampling {
    /// [s].
    pub intruder_interval: f64,
    /// [s].
    pub profile_interval: f64,
    /// In bed diameters.
    pub bin_width: f64,
    /// [s]; 0 for none.
    pub snapshot_interval: f64,
    /// Wall-clock seconds.
    pub checkpoint_interval: f64,
}

/// How ξ is advanced (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum TangentialScheme {
    Plain,
    Synchronized,
}

/// Numerical options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EngineOptions {
    /// In bed diameters.
    pub skin: f64,
    pub tangential_scheme: TangentialScheme,
    /// None: all cores.
    pub threads: Option<usize>,
    pub max_overlap_fraction: f64,
    pub max_rayleigh_fraction: f64,
}

/// A resolved scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub seed: u64,
    pub bed: BedMaterial,
    /// L_x, L_y, h in bed diameters.
    pub domain: [f64; 3],
    pub flow: Flow,
    /// None for a free surface.
    pub lid: Option<LidSpec>,
    pub intruder: IntruderSpec,
    pub time: Durations,
    pub sampling: Sampling,
    pub engine: EngineOptions,
}

fn positive(field: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(field, v, "must be positive"))
    }
}

fn non_negative(field: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(field, v, "must be zero or positive"))
    }
}

fn within(field: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<f64, ScenarioError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(
            field,
            v,
            format!("must lie in [{lo}, {hi}] ({what})"),
        ))
    }
}

/// Refuses a key that has no meaning for the flow type, saying why.
fn not_for(
    field: &str,
    value: Option<impl std::fmt::Display>,
    why: &str,
) -> Result<(), ScenarioError> {
    match value {
        Some(v) => Err(ScenarioError::invalid(field, v, why)),
        None => Ok(()),
    }
}

impl RawScenario {
    /// Fills in the defaults and checks every value, naming the field of the first problem.
    pub fn resolve(&self) -> Result<Scenario, ScenarioError> {
        match self.version {
            Some(FORMAT_VERSION) => {}
            Some(v) => {
                return Err(ScenarioError::invalid(
                    "version",
                    v,
                    format!("this segforce reads version {FORMAT_VERSION}"),
                ))
            }
            None => {
                return Err(ScenarioError::invalid(
                    "version",
                    "(missing)",
                    format!("write `version = {FORMAT_VERSION}` at the top"),
                ))
            }
        }
        let b = &self.bed;
        let bed = BedMaterial {
            diameter: positive("bed.diameter", b.diameter.unwrap_or(0.005))?,
            density: positive("bed.density", b.density.unwrap_or(2500.0))?,
            polydispersity: within(
                "bed.polydispersity",
                b.polydispersity.unwrap_or(0.1),
                0.0,
                0.4,
                "a fraction of d",
            )?,
            youngs_modulus: positive("bed.youngs_modulus", b.youngs_modulus.unwrap_or(5e7))?,
            poisson_ratio: within(
                "bed.poisson_ratio",
                b.poisson_ratio.unwrap_or(0.4),
                0.0,
                0.5,
                "elastic solids",
            )?,
            restitution: within(
                "bed.restitution",
                b.restitution.unwrap_or(0.8),
                1e-3,
                1.0,
                "a dissipative impact",
            )?,
            friction: non_negative("bed.friction", b.friction.unwrap_or(0.5))?,
        };
        let flow = self.flow.resolve()?;
        let lid = match flow.overburden_pressure() {
            Some(p0) => Some(LidSpec {
                mass: positive(
                    "lid.mass",
                    self.lid
                        .mass
                        .unwrap_or(2.0 * bed.diameter * 0.6 * bed.density),
                )?,
                damping: positive("lid.damping", self.lid.damping.unwrap_or(p0 / 0.9))?,
            }),
            None => {
                let why = "a chute flow has a free surface: there is no lid";
                not_for("lid.mass", self.lid.mass, why)?;
                not_for("lid.damping", self.lid.damping, why)?;
                None
            }
        };
        let i = &self.intruder;
        let silo = matches!(flow, Flow::WallDriven { angle, .. } if angle == 90.0);
        let intruder = IntruderSpec {
            size_ratio: positive("intruder.size_ratio", i.size_ratio.unwrap_or(2.0))?,
            density_ratio: positive("intruder.density_ratio", i.density_ratio.unwrap_or(1.0))?,
            spring_stiffness: non_negative(
                "intruder.spring_stiffness",
                i.spring_stiffness.unwrap_or(100.0),
            )?,
            tether_height: within(
                "intruder.tether_height",
                i.tether_height.unwrap_or(if silo { 0.25 } else { 0.5 }),
                0.0,
                1.0,
                "a fraction of the depth",
            )?,
        };
        let d = &self.domain;
        let domain = [
            positive("domain.length", d.length.unwrap_or(30.0))?,
            positive("domain.width", d.width.unwrap_or(20.0))?,
            positive("domain.depth", d.depth.unwrap_or(40.0))?,
        ];
        // Periodic images of the intruder must not meet, nor feel each other through one
        // layer of bed: at least the intruder diameter plus four bed diameters.
        let r = intruder.size_ratio.max(1.0);
        for (k, name) in [(0, "domain.length"), (1, "domain.width")] {
            if domain[k] < r + 4.0 || domain[k] < 6.0 {
                return Err(ScenarioError::invalid(
                    name,
                    domain[k],
                    format!("the box is too thin for an intruder of R = {}: it needs at least {} bed diameters", intruder.size_ratio, (r + 4.0).max(6.0)),
                ));
            }
        }
        // The intruder must fit between the walls with at least two bed layers either side.
        let half = 0.5 * intruder.size_ratio;
        let (below, above) = (
            intruder.tether_height * domain[2] - half,
            (1.0 - intruder.tether_height) * domain[2] - half,
        );
        if below < 2.0
            || (flow.has_top_wall() && above < 2.0)
            || (!flow.has_top_wall() && above < 0.0)
        {
            return Err(ScenarioError::invalid(
                "intruder.tether_height",
                intruder.tether_height,
                format!(
                    "an intruder of R = {} tethered at z₀ = {:.1} d in a bed {} d deep does not fit with two bed layers between it and the walls",
                    intruder.size_ratio,
                    intruder.tether_height * domain[2],
                    domain[2]
                ),
            ));
        }
        let t = &self.time;
        let time = Durations {
            time_step: positive("time.time_step", t.time_step.unwrap_or(1e-5))?,
            settling: non_negative("time.settling", t.settling.unwrap_or(0.7))?,
            shear_ramp: non_negative("time.shear_ramp", t.shear_ramp.unwrap_or(0.05))?,
            transient: non_negative("time.transient", t.transient.unwrap_or(1.0))?,
            averaging: positive("time.averaging", t.averaging.unwrap_or(2.0))?,
        };
        let s = &self.sampling;
        let sampling = Sampling {
            intruder_interval: positive(
                "sampling.intruder_interval",
                s.intruder_interval.unwrap_or(1e-4),
            )?,
            profile_interval: positive(
                "sampling.profile_interval",
                s.profile_interval.unwrap_or(0.002),
            )?,
            bin_width: positive("sampling.bin_width", s.bin_width.unwrap_or(1.0))?,
            snapshot_interval: non_negative(
                "sampling.snapshot_interval",
                s.snapshot_interval.unwrap_or(0.5),
            )?,
            checkpoint_interval: positive(
                "sampling.checkpoint_interval",
                s.checkpoint_interval.unwrap_or(60.0),
            )?,
        };
        for (name, v) in [
            ("sampling.intruder_interval", sampling.intruder_interval),
            ("sampling.profile_interval", sampling.profile_interval),
        ] {
            if v < time.time_step {
                return Err(ScenarioError::invalid(
                    name,
                    v,
                    format!("shorter than the time step {} s", time.time_step),
                ));
            }
        }
        if sampling.profile_interval > time.averaging {
            return Err(ScenarioError::invalid(
                "sampling.profile_interval",
                sampling.profile_interval,
                format!(
                    "longer than the averaging window {} s: no profile would be sampled",
                    time.averaging
                ),
            ));
        }
        let e = &self.engine;
        let tangential_scheme = match e.tangential_scheme.as_deref() {
            None if intruder.size_ratio > 3.0 => TangentialScheme::Synchronized,
            None | Some("plain") => TangentialScheme::Plain,
            Some("synchronized") => TangentialScheme::Synchronized,
            Some(other) => {
                return Err(ScenarioError::invalid(
                    "engine.tangential_scheme",
                    other,
                    "must be `plain` or `synchronized`",
                ))
            }
        };
        let engine = EngineOptions {
            skin: within(
                "engine.skin",
                e.skin.unwrap_or(0.2),
                0.01,
                1.0,
                "a fraction of d",
            )?,
            tangential_scheme,
            threads: match e.threads {
                Some(0) => {
                    return Err(ScenarioError::invalid(
                        "engine.threads",
                        0,
                        "must be at least 1",
                    ))
                }
                t => t,
            },
            max_overlap_fraction: within(
                "engine.max_overlap_fraction",
                e.max_overlap_fraction.unwrap_or(0.25),
                1e-3,
                1.0,
                "of the smaller radius",
            )?,
            max_rayleigh_fraction: within(
                "engine.max_rayleigh_fraction",
                e.max_rayleigh_fraction.unwrap_or(0.2),
                1e-3,
                1.0,
                "of the Rayleigh time",
            )?,
        };
        Ok(Scenario {
            seed: self.seed.unwrap_or(1),
            bed,
            domain,
            flow,
            lid,
            intruder,
            time,
            sampling,
            engine,
        })
    }
}

impl RawFlow {
    /// Refuses the keys of a controlled-velocity flow in a flow that `driven` otherwise.
    fn no_imposed_profile(&self, driven: &str) -> Result<(), ScenarioError> {
        let why = format!("{driven}; the stabilizing force and imposed profile belong to controlled-velocity flows");
        not_for(
            "flow.stabilizing_coefficient",
            self.stabilizing_coefficient,
            &why,
        )?;
        not_for("flow.profile", self.profile.as_deref(), &why)?;
        not_for("flow.normalized_curvature", self.normalized_curvature, &why)?;
        not_for("flow.exponent", self.exponent, &why)?;
        not_for("flow.length", self.length, &why)
    }

    fn resolve(&self) -> Result<Flow, ScenarioError> {
        let kind = self.kind.as_deref().unwrap_or("controlled-velocity");
        let confined =
            |default_pressure: f64, default_rate: f64| -> Result<(f64, f64), ScenarioError> {
                Ok((
                    positive(
                        "flow.overburden_pressure",
                        self.overburden_pressure.unwrap_or(default_pressure),
                    )?,
                    positive("flow.shear_rate", self.shear_rate.unwrap_or(default_rate))?,
                ))
            };
        let gravity = |default: f64| non_negative("flow.gravity", self.gravity.unwrap_or(default));
        match kind {
            "controlled-velocity" => {
                not_for("flow.angle", self.angle, "a controlled-velocity flow keeps gravity along −z (g_x = 0); tilt gravity in a wall-driven flow")?;
                let (overburden_pressure, shear_rate) = confined(1000.0, 30.0)?;
                let profile = match self.profile.as_deref().unwrap_or("quadratic") {
                    "quadratic" => ProfileShape::Quadratic,
                    "linear" => ProfileShape::Linear,
                    "power-law" => ProfileShape::PowerLaw {
                        exponent: positive(
                            "flow.exponent",
                            self.exponent.ok_or_else(|| {
                                ScenarioError::invalid(
                                    "flow.exponent",
                                    "(missing)",
                                    "a power-law profile needs its exponent",
                                )
                            })?,
                        )?,
                    },
                    "exponential" => {
                        let length = self.length.ok_or_else(|| {
                            ScenarioError::invalid(
                                "flow.length",
                                "(missing)",
                                "an exponential profile needs its length λ / d",
                            )
                        })?;
                        if length == 0.0 || !length.is_finite() {
                            return Err(ScenarioError::invalid(
                                "flow.length",
                                length,
                                "must be non-zero",
                            ));
                        }
                        ProfileShape::Exponential { length }
                    }
                    other => {
                        return Err(ScenarioError::invalid(
                            "flow.profile",
                            other,
                            "must be quadratic, linear, power-law or exponential",
                        ))
                    }
                };
                let normalized_curvature = self.normalized_curvature.unwrap_or(0.0);
                if !matches!(profile, ProfileShape::Quadratic) {
                    not_for(
                        "flow.normalized_curvature",
                        self.normalized_curvature,
                        "only the quadratic profile of eq. (2.1) takes a curvature",
                    )?;
                }
                if !matches!(profile, ProfileShape::PowerLaw { .. }) {
                    not_for(
                        "flow.exponent",
                        self.exponent,
                        "only a power-law profile takes an exponent",
                    )?;
                }
                if !matches!(profile, ProfileShape::Exponential { .. }) {
                    not_for(
                        "flow.length",
                        self.length,
                        "only an exponential profile takes a length",
                    )?;
                }
                // u(z) must not run backwards: γ̇(0) = γ̇₀ (1 − C₀h/2γ̇₀) ≥ 0.
                within(
                    "flow.normalized_curvature",
                    normalized_curvature,
                    -2.0,
                    2.0,
                    "beyond ±2 the imposed profile reverses near a wall",
                )?;
                Ok(Flow::ControlledVelocity {
                    overburden_pressure,
                    shear_rate,
                    normalized_curvature,
                    profile,
                    stabilizing_coefficient: positive(
                        "flow.stabilizing_coefficient",
                        self.stabilizing_coefficient.unwrap_or(0.1),
                    )?,
                    gravity: gravity(0.0)?,
                })
            }
            "wall-driven" => {
                self.no_imposed_profile("a wall-driven flow is driven by its top wall alone")?;
                let (overburden_pressure, shear_rate) = confined(1500.0, 20.0)?;
                Ok(Flow::WallDriven {
                    overburden_pressure,
                    shear_rate,
                    gravity: gravity(9.81)?,
                    angle: within(
                        "flow.angle",
                        self.angle.unwrap_or(0.0),
                        0.0,
                        90.0,
                        "0 horizontal, 90 vertical silo",
                    )?,
                })
            }
            "chute" => {
                let why = "a chute flow has a free surface: there is no top wall to hold a pressure or to drive the flow";
                not_for("flow.overburden_pressure", self.overburden_pressure, why)?;
                not_for("flow.shear_rate", self.shear_rate, why)?;
                self.no_imposed_profile("a chute flow is driven by gravity alone")?;
                let g = positive("flow.gravity", self.gravity.unwrap_or(9.81))?;
                Ok(Flow::Chute {
                    gravity: g,
                    angle: within(
                        "flow.angle",
                        self.angle.unwrap_or(24.0),
                        1.0,
                        60.0,
                        "a chute inclination",
                    )?,
                })
            }
            other => Err(ScenarioError::invalid(
                "flow.type",
                other,
                "must be controlled-velocity, wall-driven or chute",
            )),
        }
    }
}

impl Scenario {
    /// The scenario with every field written out, as a file that reads back to it.
    pub fn to_raw(&self) -> RawScenario {
        let b = self.bed;
        let flow = match self.flow {
            Flow::ControlledVelocity {
                overburden_pressure,
                shear_rate,
                normalized_curvature,
                profile,
                stabilizing_coefficient,
                gravity,
            } => {
                let (name, exponent, length, curvature) = match profile {
                    ProfileShape::Quadratic => {
                        ("quadratic", None, None, Some(normalized_curvature))
                    }
                    ProfileShape::Linear => ("linear", None, None, None),
                    ProfileShape::PowerLaw { exponent } => {
                        ("power-law", Some(exponent), None, None)
                    }
                    ProfileShape::Exponential { length } => {
                        ("exponential", None, Some(length), None)
                    }
                };
                RawFlow {
                    kind: Some(self.flow.name().into()),
                    overburden_pressure: Some(overburden_pressure),
                    shear_rate: Some(shear_rate),
                    normalized_curvature: curvature,
                    profile: Some(name.into()),
                    exponent,
                    length,
                    stabilizing_coefficient: Some(stabilizing_coefficient),
                    gravity: Some(gravity),
                    angle: None,
                }
            }
            Flow::WallDriven {
                overburden_pressure,
                shear_rate,
                gravity,
                angle,
            } => RawFlow {
                kind: Some(self.flow.name().into()),
                overburden_pressure: Some(overburden_pressure),
                shear_rate: Some(shear_rate),
                gravity: Some(gravity),
                angle: Some(angle),
                ..Default::default()
            },
            Flow::Chute { gravity, angle } => RawFlow {
                kind: Some(self.flow.name().into()),
                gravity: Some(gravity),
                angle: Some(angle),
                ..Default::default()
            },
        };
        RawScenario {
            version: Some(FORMAT_VERSION),
            seed: Some(self.seed),
            bed: RawBed {
                diameter: Some(b.diameter),
                density: Some(b.density),
                polydispersity: Some(b.polydispersity),
                youngs_modulus: Some(b.youngs_modulus),
                poisson_ratio: Some(b.poisson_ratio),
                restitution: Some(b.restitution),
                friction: Some(b.friction),
            },
            domain: RawDomain {
                length: Some(self.domain[0]),
                width: Some(self.domain[1]),
                depth: Some(self.domain[2]),
            },
            flow,
            lid: RawLid {
                mass: self.lid.map(|l| l.mass),
                damping: self.lid.map(|l| l.damping),
            },
            intruder: RawIntruder {
                size_ratio: Some(self.intruder.size_ratio),
                density_ratio: Some(self.intruder.density_ratio),
                spring_stiffness: Some(self.intruder.spring_stiffness),
                tether_height: Some(self.intruder.tether_height),
            },
            time: RawTime {
                time_step: Some(self.time.time_step),
                settling: Some(self.time.settling),
                shear_ramp: Some(self.time.shear_ramp),
                transient: Some(self.time.transient),
                averaging: Some(self.time.averaging),
            },
            sampling: RawSampling {
                intruder_interval: Some(self.sampling.intruder_interval),
                profile_interval: Some(self.sampling.profile_interval),
                bin_width: Some(self.sampling.bin_width),
                snapshot_interval: Some(self.sampling.snapshot_interval),
                checkpoint_interval: Some(self.sampling.checkpoint_interval),
            },
            engine: RawEngine {
                skin: Some(self.engine.skin),
                tangential_scheme: Some(
                    match self.engine.tangential_scheme {
                        TangentialScheme::Plain => "plain",
                        TangentialScheme::Synchronized => "synchronized",
                    }
                    .into(),
                ),
                threads: self.engine.threads,
                max_overlap_fraction: Some(self.engine.max_overlap_fraction),
                max_rayleigh_fraction: Some(self.engine.max_rayleigh_fraction),
            },
        }
    }

    /// The resolved scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_raw()).expect("a resolved scenario serializes")
    }

    /// A smoke-run version: a small box (still a few intruder diameters wide) and short
    /// phases, everything else unchanged.
    pub fn quick(&self) -> Scenario {
        let r = self.intruder.size_ratio.max(1.0);
        let mut s = self.clone();
        s.domain = [
            (r + 6.0).max(10.0).min(self.domain[0]),
            (r + 6.0).max(8.0).min(self.domain[1]),
            (2.0 * r + 12.0).max(20.0).min(self.domain[2]),
        ];
        // The pour of a randomly inserted bed grows a little faster than in proportion to its
        // depth (it starts about 0.93 h − 2 d deeper than h): in proportion, with a quarter
        // to spare, a settling time that covers the full bed's pour covers the quick one's.
        let depth_ratio = s.domain[2] / self.domain[2];
        s.time.settling = self.time.settling * (1.25 * depth_ratio).min(1.0);
        s.time.shear_ramp = self.time.shear_ramp.min(0.02);
        s.time.transient = self.time.transient.min(0.1);
        s.time.averaging = self.time.averaging.min(0.2);
        s.sampling.profile_interval = self.sampling.profile_interval.min(0.01);
        s.sampling.snapshot_interval = if self.sampling.snapshot_interval > 0.0 {
            0.1
        } else {
            0.0
        };
        s
    }
}
