//! A NaN as the run's JSON files hold it, and back: serde_json writes a NaN `f64` as null,
//! and a reader of those files takes null as NaN again. A missing field stays an error.

use serde::{Deserialize, Deserializer};

/// An `f64` field that may be null (a value that could not be computed).
pub fn f64<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::NAN))
}
