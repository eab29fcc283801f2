//! The intruders of a run: their size, density and tether, how many and at which heights,
//! and where they sit in x–y (docs/intruders.md).

use serde::Serialize;

use crate::defaults;
use crate::raw::RawIntruder;
use crate::resolve::{non_negative, positive, within};
use crate::{Number, ScenarioError};

/// The intruders and their tethers, alike but for their heights.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IntruderSpec {
    /// R [-].
    pub size_ratio: f64,
    /// R_ρ [-].
    pub density_ratio: f64,
    /// k [N/m].
    pub spring_stiffness: f64,
    /// z₀ / h of each intruder [-], one entry per intruder.
    pub tether_heights: Vec<f64>,
    /// The least surface separation of two intruders, periodic images included, in bed
    /// diameters.
    pub min_separation: f64,
}

/// Where one intruder sits: x and y in bed diameters, and its tether height z₀ / h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub x: f64,
    pub y: f64,
    pub tether_height: f64,
}

impl IntruderSpec {
    /// How many intruders.
    pub fn count(&self) -> usize {
        self.tether_heights.len()
    }

    /// Each intruder's place in a box `length` × `width` (bed diameters): the sites of the
    /// `n_x × n_y` lattice (`n_x n_y ≥ N`, filled row by row) whose periodic spacing
    /// `min(L_x/n_x, L_y/n_y)` is largest, the fewest empty sites breaking ties. One
    /// intruder sits in the middle of the box.
    pub fn placements(&self, length: f64, width: f64) -> Vec<Placement> {
        let n = self.count();
        let spacing = |(nx, ny): (usize, usize)| (length / nx as f64).min(width / ny as f64);
        let (nx, ny) = (1..=n)
            .map(|nx| (nx, n.div_ceil(nx)))
            .max_by(|&a, &b| {
                spacing(a)
                    .total_cmp(&spacing(b))
                    .then((b.0 * b.1).cmp(&(a.0 * a.1)))
            })
            .unwrap_or((1, 1));
        self.tether_heights
            .iter()
            .enumerate()
            .map(|(k, &tether_height)| Placement {
                x: ((k % nx) as f64 + 0.5) * length / nx as f64,
                y: ((k / nx) as f64 + 0.5) * width / ny as f64,
                tether_height,
            })
            .collect()
    }

    /// The least surface-to-surface distance between two intruders in the box `domain`
    /// (bed diameters; heights at the nominal depth), the nearest periodic image of each
    /// pair counted; infinite for one intruder.
    pub fn closest_approach(&self, domain: [f64; 3]) -> f64 {
        let places = self.placements(domain[0], domain[1]);
        let image = |d: f64, l: f64| {
            let d = d.rem_euclid(l);
            d.min(l - d)
        };
        let mut closest = f64::INFINITY;
        for (i, a) in places.iter().enumerate() {
            for b in &places[i + 1..] {
                let dx = image(a.x - b.x, domain[0]);
                let dy = image(a.y - b.y, domain[1]);
                let dz = (a.tether_height - b.tether_height) * domain[2];
                closest = closest.min((dx * dx + dy * dy + dz * dz).sqrt() - self.size_ratio);
            }
        }
        closest
    }
}

/// The intruders of `raw` in a box `domain` (bed diameters) whose flow puts a lone
/// intruder at `default_height` and has a top wall or not.
pub(crate) fn resolve(
    raw: &RawIntruder,
    default_height: f64,
    domain: [f64; 3],
    has_top_wall: bool,
) -> Result<IntruderSpec, ScenarioError> {
    let height =
        |field: &str, value: f64| within(field, value, 0.0, 1.0, "a fraction of the depth");
    let (tether_heights, placement_field) = match &raw.tether_heights {
        Some(heights) => {
            let given = [
                (
                    "intruder.tether_height",
                    raw.tether_height.map(|h| Number(h).to_string()),
                ),
                ("intruder.count", raw.count.map(|n| n.to_string())),
            ];
            if let Some((field, Some(value))) = given.into_iter().find(|(_, v)| v.is_some()) {
                return Err(ScenarioError::invalid(
                    field,
                    value,
                    "intruder.tether_heights places one intruder at each height: give it or tether_height and count, not both",
                ));
            }
            if heights.is_empty() || heights.len() as u64 > defaults::intruder::MAX_COUNT {
                return Err(ScenarioError::invalid(
                    "intruder.tether_heights",
                    format!("a list of {}", heights.len()),
                    format!("needs 1 to {} heights", defaults::intruder::MAX_COUNT),
                ));
            }
            let heights = heights
                .iter()
                .map(|&h| height("intruder.tether_heights", h))
                .collect::<Result<Vec<f64>, _>>()?;
            (heights, "intruder.tether_heights")
        }
        None => {
            let count = raw.count.unwrap_or(defaults::intruder::COUNT);
            if !(1..=defaults::intruder::MAX_COUNT).contains(&count) {
                return Err(ScenarioError::invalid(
                    "intruder.count",
                    count,
                    format!("must be 1 to {}", defaults::intruder::MAX_COUNT),
                ));
            }
            let h = height(
                "intruder.tether_height",
                raw.tether_height.unwrap_or(default_height),
            )?;
            (vec![h; count as usize], "intruder.tether_height")
        }
    };
    let spec = IntruderSpec {
        size_ratio: positive(
            "intruder.size_ratio",
            raw.size_ratio.unwrap_or(defaults::intruder::SIZE_RATIO),
        )?,
        density_ratio: positive(
            "intruder.density_ratio",
            raw.density_ratio
                .unwrap_or(defaults::intruder::DENSITY_RATIO),
        )?,
        spring_stiffness: non_negative(
            "intruder.spring_stiffness",
            raw.spring_stiffness
                .unwrap_or(defaults::intruder::SPRING_STIFFNESS),
        )?,
        tether_heights,
        min_separation: non_negative(
            "intruder.min_separation",
            raw.min_separation
                .unwrap_or(defaults::intruder::MIN_SEPARATION),
        )?,
    };
    // Periodic images of an intruder must not meet, nor feel each other through one layer
    // of bed: at least the intruder diameter plus four bed diameters.
    let r = spec.size_ratio.max(1.0);
    for (k, name) in [(0, "domain.length"), (1, "domain.width")] {
        if domain[k] < r + 4.0 || domain[k] < 6.0 {
            return Err(ScenarioError::invalid(
                name,
                Number(domain[k]),
                format!(
                    "the box is too thin for an intruder of R = {}: it needs at least {} bed diameters",
                    spec.size_ratio,
                    (r + 4.0).max(6.0)
                ),
            ));
        }
    }
    // Each intruder must fit between the walls with at least two bed layers either side.
    let half = 0.5 * spec.size_ratio;
    for &h in &spec.tether_heights {
        let (below, above) = (h * domain[2] - half, (1.0 - h) * domain[2] - half);
        if below < 2.0 || (has_top_wall && above < 2.0) || (!has_top_wall && above < 0.0) {
            return Err(ScenarioError::invalid(
                placement_field,
                Number(h),
                format!(
                    "an intruder of R = {} tethered at z₀ = {:.1} d in a bed {} d deep does not fit with two bed layers between it and the walls",
                    spec.size_ratio,
                    h * domain[2],
                    domain[2]
                ),
            ));
        }
    }
    let closest = spec.closest_approach(domain);
    if closest < spec.min_separation {
        return Err(ScenarioError::invalid(
            if raw.tether_heights.is_some() {
                "intruder.tether_heights"
            } else {
                "intruder.count"
            },
            match &raw.tether_heights {
                Some(_) => format!("{:?}", spec.tether_heights),
                None => spec.count().to_string(),
            },
            format!(
                "{} intruders of R = {} in a {} d × {} d box come within {:.2} d of each other (surface to surface), less than intruder.min_separation = {} d: place fewer or widen the box",
                spec.count(),
                spec.size_ratio,
                Number(domain[0]),
                Number(domain[1]),
                closest,
                Number(spec.min_separation)
            ),
        ));
    }
    Ok(spec)
}

/// `spec` as the file says it: `tether_height` and `count` when the heights are all alike,
/// else `tether_heights`.
pub(crate) fn to_raw(spec: &IntruderSpec) -> RawIntruder {
    let first = spec.tether_heights[0];
    let alike = spec.tether_heights.iter().all(|&h| h == first);
    RawIntruder {
        size_ratio: Some(spec.size_ratio),
        density_ratio: Some(spec.density_ratio),
        spring_stiffness: Some(spec.spring_stiffness),
        tether_height: alike.then_some(first),
        count: (alike && spec.count() > 1).then_some(spec.count() as u64),
        tether_heights: (!alike).then(|| spec.tether_heights.clone()),
        min_separation: Some(spec.min_separation),
    }
}
