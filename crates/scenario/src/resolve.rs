//! The resolved scenario: every default filled in, every value checked.

use crate::defaults;
use crate::flow::Flow;
use crate::raw::*;
use crate::IntruderSpec;
use crate::{Number, ScenarioError};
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

/// The lid's z-dynamics per unit area (confined flows).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LidSpec {
    /// M / A [kg/m²].
    pub mass: f64,
    /// c / A once sheared [Pa s/m].
    pub damping: f64,
}

/// Time step and phase durations [s].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Durations {
    pub time_step: f64,
    pub settling: f64,
    pub shear_ramp: f64,
    pub transient: f64,
    /// The averaging window; with a target error, the least one.
    pub averaging: f64,
    /// F_seg's standard error [N] at which a run ends its averaging window, checked every
    /// tenth of `averaging` once `averaging` has passed; None for a fixed window.
    pub target_error: Option<f64>,
    /// The longest averaging window (`averaging` without a target error).
    pub max_averaging: f64,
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

/// How ξ is advanced (docs/contact-law.md §4–5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum TangentialScheme {
    Plain,
    Synchronized,
}

/// The normal contact law (docs/contact-law.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum NormalModel {
    /// k_n = 4/3 Y* sqrt(R* δ), the study's law.
    Hertz,
    /// A linear spring whose stiffness is Hertz's at the characteristic impact speed V.
    Hooke {
        /// V [m/s].
        characteristic_velocity: f64,
    },
}

/// Numerical options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EngineOptions {
    /// In bed diameters.
    pub skin: f64,
    pub tangential_scheme: TangentialScheme,
    pub normal_model: NormalModel,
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

pub(crate) fn positive(field: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(field, Number(v), "must be positive"))
    }
}

pub(crate) fn non_negative(field: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(
            field,
            Number(v),
            "must be zero or positive",
        ))
    }
}

pub(crate) fn within(
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    what: &str,
) -> Result<f64, ScenarioError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(ScenarioError::invalid(
            field,
            Number(v),
            format!("must lie in [{}, {}] ({what})", Number(lo), Number(hi)),
        ))
    }
}

/// Refuses a key that has no meaning for the flow type, saying why.
pub(crate) fn not_for(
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
            diameter: within(
                "bed.diameter",
                b.diameter.unwrap_or(defaults::bed::DIAMETER),
                defaults::bed::DIAMETER_RANGE.0,
                defaults::bed::DIAMETER_RANGE.1,
                "metres",
            )?,
            density: positive("bed.density", b.density.unwrap_or(defaults::bed::DENSITY))?,
            polydispersity: within(
                "bed.polydispersity",
                b.polydispersity.unwrap_or(defaults::bed::POLYDISPERSITY),
                0.0,
                0.4,
                "a fraction of d",
            )?,
            youngs_modulus: within(
                "bed.youngs_modulus",
                b.youngs_modulus.unwrap_or(defaults::bed::YOUNGS_MODULUS),
                defaults::bed::YOUNGS_MODULUS_RANGE.0,
                defaults::bed::YOUNGS_MODULUS_RANGE.1,
                "Pa: a thousand times diamond's 1.2e12 at most",
            )?,
            poisson_ratio: within(
                "bed.poisson_ratio",
                b.poisson_ratio.unwrap_or(defaults::bed::POISSON_RATIO),
                0.0,
                0.5,
                "elastic solids",
            )?,
            restitution: within(
                "bed.restitution",
                b.restitution.unwrap_or(defaults::bed::RESTITUTION),
                1e-3,
                1.0,
                "a dissipative impact",
            )?,
            friction: non_negative(
                "bed.friction",
                b.friction.unwrap_or(defaults::bed::FRICTION),
            )?,
        };
        let flow = self.flow.resolve()?;
        let lid = match flow.overburden_pressure() {
            Some(p0) => Some(LidSpec {
                mass: positive(
                    "lid.mass",
                    self.lid
                        .mass
                        // The lid weighs as much as its layers of bed at φ = 0.6.
                        .unwrap_or(defaults::lid::MASS_LAYERS * bed.diameter * 0.6 * bed.density),
                )?,
                damping: positive(
                    "lid.damping",
                    self.lid
                        .damping
                        .unwrap_or(p0 / defaults::lid::DAMPING_SPEED),
                )?,
            }),
            None => {
                let why = format!("a {} flow has a free surface: there is no lid", flow.name());
                let why = why.as_str();
                not_for("lid.mass", self.lid.mass, why)?;
                not_for("lid.damping", self.lid.damping, why)?;
                None
            }
        };
        let d = &self.domain;
        let domain = [
            positive(
                "domain.length",
                d.length.unwrap_or(defaults::domain::LENGTH),
            )?,
            positive("domain.width", d.width.unwrap_or(defaults::domain::WIDTH))?,
            positive("domain.depth", d.depth.unwrap_or(defaults::domain::DEPTH))?,
        ];
        let intruder = crate::intruders::resolve(
            &self.intruder,
            flow.spec().default_tether_height(),
            domain,
            flow.has_top_wall(),
        )?;
        let t = &self.time;
        let mut time = Durations {
            time_step: positive(
                "time.time_step",
                t.time_step.unwrap_or(defaults::time::TIME_STEP),
            )?,
            settling: non_negative(
                "time.settling",
                t.settling.unwrap_or(defaults::time::SETTLING),
            )?,
            shear_ramp: non_negative(
                "time.shear_ramp",
                t.shear_ramp.unwrap_or(defaults::time::SHEAR_RAMP),
            )?,
            transient: non_negative(
                "time.transient",
                t.transient.unwrap_or(defaults::time::TRANSIENT),
            )?,
            averaging: positive(
                "time.averaging",
                t.averaging.unwrap_or(defaults::time::AVERAGING),
            )?,
            target_error: t
                .target_error
                .map(|e| positive("time.target_error", e))
                .transpose()?,
            max_averaging: 0.0,
        };
        time.max_averaging = match (time.target_error, t.max_averaging) {
            (None, Some(_)) => {
                return Err(ScenarioError::invalid(
                    "time.max_averaging",
                    Number(t.max_averaging.unwrap_or_default()),
                    "bounds a run to a target error: give time.target_error too",
                ))
            }
            (None, None) => time.averaging,
            (Some(_), None) => defaults::time::MAX_AVERAGING_FACTOR * time.averaging,
            (Some(_), Some(max)) => {
                let max = positive("time.max_averaging", max)?;
                if max < time.averaging {
                    return Err(ScenarioError::invalid(
                        "time.max_averaging",
                        Number(max),
                        format!(
                            "is shorter than time.averaging = {} s",
                            Number(time.averaging)
                        ),
                    ));
                }
                max
            }
        };
        // A run must end: refuse a time step or durations that imply more steps than any run
        // could take (a typing slip such as 1e-300 s or 1e12 s), before anything runs.
        let steps = (time.settling + time.transient + time.max_averaging) / time.time_step;
        if steps.is_nan() || steps > defaults::time::MAX_STEPS {
            return Err(ScenarioError::invalid(
                "time.time_step",
                Number(time.time_step),
                format!(
                    "the phases ({} s in all) would take {steps:.3e} steps, more than the {:.0e} \
                     a run may take",
                    time.settling + time.transient + time.max_averaging,
                    defaults::time::MAX_STEPS
                ),
            ));
        }
        let s = &self.sampling;
        let sampling = Sampling {
            intruder_interval: positive(
                "sampling.intruder_interval",
                s.intruder_interval
                    .unwrap_or(defaults::sampling::INTRUDER_INTERVAL),
            )?,
            profile_interval: positive(
                "sampling.profile_interval",
                s.profile_interval
                    .unwrap_or(defaults::sampling::PROFILE_INTERVAL),
            )?,
            bin_width: positive(
                "sampling.bin_width",
                s.bin_width.unwrap_or(defaults::sampling::BIN_WIDTH),
            )?,
            snapshot_interval: non_negative(
                "sampling.snapshot_interval",
                s.snapshot_interval
                    .unwrap_or(defaults::sampling::SNAPSHOT_INTERVAL),
            )?,
            checkpoint_interval: positive(
                "sampling.checkpoint_interval",
                s.checkpoint_interval
                    .unwrap_or(defaults::sampling::CHECKPOINT_INTERVAL),
            )?,
        };
        if sampling.checkpoint_interval < defaults::sampling::MIN_CHECKPOINT_INTERVAL {
            return Err(ScenarioError::invalid(
                "sampling.checkpoint_interval",
                Number(sampling.checkpoint_interval),
                format!(
                    "seconds of wall-clock time between checkpoints: under {} s a full-size \
                     bed would write its whole state at nearly every step",
                    defaults::sampling::MIN_CHECKPOINT_INTERVAL
                ),
            ));
        }
        for (name, v) in [
            ("sampling.intruder_interval", sampling.intruder_interval),
            ("sampling.profile_interval", sampling.profile_interval),
        ] {
            if v < time.time_step {
                return Err(ScenarioError::invalid(
                    name,
                    Number(v),
                    format!("shorter than time.time_step = {} s", Number(time.time_step)),
                ));
            }
        }
        if sampling.intruder_interval * defaults::sampling::MIN_INTRUDER_SAMPLES > time.averaging {
            // Named by the one the user set away from its default (the window, else the
            // interval).
            let (field, value) = if self.time.averaging.is_some() {
                ("time.averaging", time.averaging)
            } else {
                ("sampling.intruder_interval", sampling.intruder_interval)
            };
            return Err(ScenarioError::invalid(
                field,
                Number(value),
                format!(
                    "the averaging window of {} s would hold fewer than {} intruder samples \
                     (one every sampling.intruder_interval = {} s), too few for a mean and its \
                     error",
                    Number(time.averaging),
                    defaults::sampling::MIN_INTRUDER_SAMPLES,
                    Number(sampling.intruder_interval)
                ),
            ));
        }
        let bins = defaults::sampling::PROFILE_SPAN * domain[2] / sampling.bin_width;
        if bins < defaults::sampling::MIN_BINS as f64 || bins > defaults::sampling::MAX_BINS as f64
        {
            return Err(ScenarioError::invalid(
                "sampling.bin_width",
                Number(sampling.bin_width),
                format!(
                    "the profile spans {:.1} d and would have {bins:.0} bins: it needs {} to {}",
                    defaults::sampling::PROFILE_SPAN * domain[2],
                    defaults::sampling::MIN_BINS,
                    defaults::sampling::MAX_BINS
                ),
            ));
        }
        if sampling.profile_interval > time.averaging {
            return Err(ScenarioError::invalid(
                "sampling.profile_interval",
                Number(sampling.profile_interval),
                format!(
                    "longer than the averaging window {} s: no profile would be sampled",
                    time.averaging
                ),
            ));
        }
        let e = &self.engine;
        let tangential_scheme = match e.tangential_scheme.as_deref() {
            None if intruder.size_ratio > defaults::engine::SYNCHRONIZED_ABOVE_SIZE_RATIO => {
                TangentialScheme::Synchronized
            }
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
        let normal_model = match (e.normal_model.as_deref(), e.characteristic_velocity) {
            (None | Some("hertz"), None) => NormalModel::Hertz,
            (None | Some("hertz"), Some(v)) => {
                return Err(ScenarioError::invalid(
                    "engine.characteristic_velocity",
                    Number(v),
                    "is Hooke's: set engine.normal_model = \"hooke\" with it, or leave it out",
                ))
            }
            (Some("hooke"), Some(v)) => NormalModel::Hooke {
                characteristic_velocity: positive("engine.characteristic_velocity", v)?,
            },
            (Some("hooke"), None) => {
                return Err(ScenarioError::invalid(
                    "engine.normal_model",
                    "hooke",
                    "needs engine.characteristic_velocity, the impact speed [m/s] that sets \
                     its stiffness",
                ))
            }
            (Some(other), _) => {
                return Err(ScenarioError::invalid(
                    "engine.normal_model",
                    other,
                    "must be `hertz` or `hooke`",
                ))
            }
        };
        let engine = EngineOptions {
            skin: within(
                "engine.skin",
                e.skin.unwrap_or(defaults::engine::SKIN),
                0.01,
                1.0,
                "a fraction of d",
            )?,
            tangential_scheme,
            normal_model,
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
                e.max_overlap_fraction
                    .unwrap_or(defaults::engine::MAX_OVERLAP_FRACTION),
                1e-3,
                1.0,
                "of the smaller radius",
            )?,
            max_rayleigh_fraction: within(
                "engine.max_rayleigh_fraction",
                e.max_rayleigh_fraction
                    .unwrap_or(defaults::engine::MAX_RAYLEIGH_FRACTION),
                1e-3,
                1.0,
                "of the Rayleigh time",
            )?,
        };
        Ok(Scenario {
            seed: self.seed.unwrap_or(defaults::SEED),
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

impl Scenario {
    /// The scenario with every field written out, as a file that reads back to it.
    pub fn to_raw(&self) -> RawScenario {
        let b = self.bed;
        let flow = self.flow.spec().to_raw();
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
            intruder: crate::intruders::to_raw(&self.intruder),
            time: RawTime {
                time_step: Some(self.time.time_step),
                settling: Some(self.time.settling),
                shear_ramp: Some(self.time.shear_ramp),
                transient: Some(self.time.transient),
                averaging: Some(self.time.averaging),
                target_error: self.time.target_error,
                max_averaging: self.time.target_error.map(|_| self.time.max_averaging),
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
                normal_model: Some(
                    match self.engine.normal_model {
                        NormalModel::Hertz => "hertz",
                        NormalModel::Hooke { .. } => "hooke",
                    }
                    .into(),
                ),
                characteristic_velocity: match self.engine.normal_model {
                    NormalModel::Hertz => None,
                    NormalModel::Hooke {
                        characteristic_velocity,
                    } => Some(characteristic_velocity),
                },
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
        s.time.max_averaging = s.time.averaging
            * (self.time.max_averaging / self.time.averaging)
                .min(defaults::time::MAX_AVERAGING_FACTOR);
        // As many intruders as the small box holds apart.
        while s.intruder.count() > 1
            && s.intruder.closest_approach(s.domain) < s.intruder.min_separation
        {
            s.intruder.tether_heights.pop();
        }
        s.sampling.profile_interval = self.sampling.profile_interval.min(0.01);
        // Enough frames to watch the flow develop: about 30 over a quick run.
        s.sampling.snapshot_interval = if self.sampling.snapshot_interval > 0.0 {
            0.025
        } else {
            0.0
        };
        s
    }
}
