//! The rise-sink crossing of a sweep over size ratios (fig. 10): where large intruders turn
//! from rising to sinking, F_seg/(m_i g_z) = 1, with its spread over the points' errors.

use segforce_campaign::fits::Row;
use serde::Serialize;

/// A sweep's points `(R, F_seg/(m_i g_z), its error)` by R, those with a weight and an
/// error.
pub fn sweep_points<'a>(rows: impl IntoIterator<Item = &'a Row>) -> Vec<(f64, f64, f64)> {
    let mut points: Vec<(f64, f64, f64)> = rows
        .into_iter()
        .filter(|r| r.weight > 0.0 && r.segregation_force_stderr > 0.0)
        .map(|r| {
            (
                r.size_ratio,
                r.segregation_force / r.weight,
                r.segregation_force_stderr / r.weight,
            )
        })
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points
}

/// The rise-sink crossing of large intruders: the largest R where `(R, ratio)` passes from
/// above 1 to below it, linearly interpolated; none where the largest R measured still
/// rises, or nothing passes from above 1 to below it.
pub fn sinking_crossing(points: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let points: Vec<(f64, f64)> = points.collect();
    if points.last()?.1 >= 1.0 {
        return None;
    }
    points.windows(2).rev().find_map(|w| {
        let ((r0, y0), (r1, y1)) = (w[0], w[1]);
        (y0 > 1.0 && y1 < 1.0).then(|| r0 + (1.0 - y0) / (y1 - y0) * (r1 - r0))
    })
}

/// Draws of the sinking crossing over the measured points' errors.
pub const CROSSING_DRAWS: usize = 20_000;

/// The sinking crossing drawn over the points' errors, each point drawn from a normal of its
/// own error (one intruder a bed: the beds' errors are independent): the 68 % interval
/// (16th to 84th percentile) among the draws that have one, and the share of draws with
/// none in the measured range.
#[derive(Serialize)]
pub struct CrossingSpread {
    pub interval_68: [f64; 2],
    pub no_crossing_probability: f64,
}

pub fn crossing_spread(points: &[(f64, f64, f64)]) -> Option<CrossingSpread> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut found: Vec<f64> = (0..CROSSING_DRAWS)
        .filter_map(|_| {
            let drawn: Vec<(f64, f64)> = points
                .iter()
                .map(|&(r, y, e)| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    (r, y + e * z)
                })
                .collect();
            sinking_crossing(drawn.into_iter())
        })
        .collect();
    if found.is_empty() {
        return None;
    }
    found.sort_by(f64::total_cmp);
    let quantile = |q: f64| found[((q * found.len() as f64) as usize).min(found.len() - 1)];
    Some(CrossingSpread {
        interval_68: [quantile(0.1587), quantile(0.8413)],
        no_crossing_probability: 1.0 - found.len() as f64 / CROSSING_DRAWS as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sinking crossing is the last passage from above 1 to below it, none where the
    /// largest R still rises; drawn over the errors, a point known to ±0.1 that sits 1 σ
    /// below 1 has no crossing before it in about 16 % of the draws, and the interval
    /// narrows as the errors do.
    #[test]
    fn the_sinking_crossing_and_its_spread() {
        let at = |points: &[(f64, f64)]| sinking_crossing(points.iter().copied());
        assert_eq!(at(&[(1.0, 2.0), (2.0, 0.5)]), Some(1.0 + 1.0 / 1.5));
        assert_eq!(at(&[(1.0, 0.5), (2.0, 2.0), (3.0, 0.0)]), Some(2.5));
        assert_eq!(at(&[(1.0, 2.0), (2.0, 1.5)]), None);
        assert_eq!(at(&[(1.0, 0.5), (2.0, 0.4)]), None);
        let spread =
            |error: f64| crossing_spread(&[(3.0, 2.0, 0.01), (4.0, 1.0 - error, error)]).unwrap();
        let wide = spread(0.1);
        assert!(
            (wide.no_crossing_probability - 0.1587).abs() < 0.01,
            "{}",
            wide.no_crossing_probability
        );
        assert!(wide.interval_68[0] < 3.95 && wide.interval_68[1] > 3.95);
        let narrow = spread(0.02);
        assert!(
            narrow.interval_68[1] - narrow.interval_68[0]
                < 0.5 * (wide.interval_68[1] - wide.interval_68[0])
        );
    }
}
