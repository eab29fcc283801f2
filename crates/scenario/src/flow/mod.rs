//! The flow configurations of the study (docs/walls-and-flows.md), one file each: its keys,
//! defaults and checks, and what it declares about itself (gravity, a lid at P₀, its
//! tether height). What a flow does to the bed (walls, forcing, reference flow) is in the
//! flows crate, again one file each. Adding a flow: a file here, one in
//! `crates/flows/src/flow/`, and a variant in [`Flow`].

pub mod chute;
pub mod controlled_velocity;
pub mod wall_driven;

pub use chute::Chute;
pub use controlled_velocity::{ControlledVelocity, ProfileShape};
pub use wall_driven::WallDriven;

use crate::raw::RawFlow;
use crate::resolve::positive;
use crate::ScenarioError;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// What every flow declares about itself.
pub trait FlowSpec {
    /// The `type` key of the flow.
    fn name(&self) -> &'static str;
    /// Gravity g [m/s²] once sheared.
    fn gravity(&self) -> [f64; 3];
    /// P₀ [Pa] held by a lid, `None` for a free surface (and then no lid).
    fn overburden_pressure(&self) -> Option<f64>;
    /// z₀ / h where the scenario does not say [-].
    fn default_tether_height(&self) -> f64 {
        crate::defaults::intruder::TETHER_HEIGHT
    }
    /// The flow's keys, every one written out.
    fn to_raw(&self) -> RawFlow;
}

/// The flow configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Flow {
    ControlledVelocity(ControlledVelocity),
    WallDriven(WallDriven),
    Chute(Chute),
}

impl Flow {
    /// The flow as what it declares.
    pub fn spec(&self) -> &dyn FlowSpec {
        match self {
            Flow::ControlledVelocity(f) => f,
            Flow::WallDriven(f) => f,
            Flow::Chute(f) => f,
        }
    }

    pub fn name(&self) -> &'static str {
        self.spec().name()
    }

    /// Whether a lid closes the bed: exactly the flows that hold an overburden pressure.
    pub fn has_top_wall(&self) -> bool {
        self.overburden_pressure().is_some()
    }

    /// Gravity g [m/s²] once sheared.
    pub fn gravity(&self) -> [f64; 3] {
        self.spec().gravity()
    }

    /// P₀ [Pa] of a confined flow.
    pub fn overburden_pressure(&self) -> Option<f64> {
        self.spec().overburden_pressure()
    }
}

/// A flow's own keys of `[flow]`, as written: a type of its own, so that a key of another
/// flow is not one of its fields and is refused before the flow is resolved, with the
/// reason the flow gives ([`OwnKeys::foreign`]).
pub trait OwnKeys: Serialize + DeserializeOwned + Default {
    /// The flow's `type`.
    const NAME: &'static str;
    /// Why `key`, a key of `[flow]` that is not this flow's, does not apply to it.
    fn foreign(key: &str) -> String;
}

/// The keys `raw` sets, each as a one-key TOML table, with its value as segforce writes it
/// (`type` aside).
fn set_keys(raw: &RawFlow) -> Vec<(String, toml::Value)> {
    let table = toml::Table::try_from(raw).expect("[flow] serializes as a table");
    table.into_iter().filter(|(key, _)| key != "type").collect()
}

/// A value of `[flow]` as error messages show it (a float as Rust writes it, `10` not `10.0`).
fn shown(value: &toml::Value) -> String {
    match value {
        toml::Value::Float(f) => f.to_string(),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl RawFlow {
    /// The keys of `[flow]` as those of flow `K`: a key that is not one of `K`'s fields is
    /// refused, naming it with the reason `K` gives.
    fn own_keys<K: OwnKeys>(&self) -> Result<K, ScenarioError> {
        let mut own = toml::Table::new();
        for (key, value) in set_keys(self) {
            let alone = toml::Table::from_iter([(key.clone(), value.clone())]);
            if toml::Value::Table(alone).try_into::<K>().is_err() {
                return Err(ScenarioError::invalid(
                    &format!("flow.{key}"),
                    shown(&value),
                    K::foreign(&key),
                ));
            }
            own.insert(key, value);
        }
        Ok(toml::Value::Table(own)
            .try_into::<K>()
            .expect("each key was accepted alone"))
    }

    /// `[flow]` written out from flow `K`'s own keys.
    pub(crate) fn of<K: OwnKeys>(keys: &K) -> RawFlow {
        let mut table = toml::Table::try_from(keys).expect("a flow's keys serialize");
        table.insert("type".into(), toml::Value::String(K::NAME.into()));
        toml::Value::Table(table)
            .try_into()
            .expect("a flow's keys are keys of [flow]")
    }

    pub(crate) fn resolve(&self) -> Result<Flow, ScenarioError> {
        match self.kind.as_deref().unwrap_or(ControlledVelocity::NAME) {
            ControlledVelocity::NAME => {
                ControlledVelocity::resolve(&self.own_keys()?).map(Flow::ControlledVelocity)
            }
            WallDriven::NAME => WallDriven::resolve(&self.own_keys()?).map(Flow::WallDriven),
            Chute::NAME => Chute::resolve(&self.own_keys()?).map(Flow::Chute),
            other => Err(ScenarioError::invalid(
                "flow.type",
                other,
                format!(
                    "must be {}, {} or {}",
                    ControlledVelocity::NAME,
                    WallDriven::NAME,
                    Chute::NAME
                ),
            )),
        }
    }
}

/// P₀ [Pa] and γ̇₀ [1/s] of a flow confined by a lid, as written or the flow's defaults.
fn confined(
    (overburden_pressure, shear_rate): (Option<f64>, Option<f64>),
    (default_pressure, default_shear_rate): (f64, f64),
) -> Result<(f64, f64), ScenarioError> {
    Ok((
        positive(
            "flow.overburden_pressure",
            overburden_pressure.unwrap_or(default_pressure),
        )?,
        positive("flow.shear_rate", shear_rate.unwrap_or(default_shear_rate))?,
    ))
}

/// g = (g sin θ, 0, −g cos θ) for gravity `g` tilted by `angle` degrees in the xz-plane.
fn tilted(g: f64, angle: f64) -> [f64; 3] {
    let theta = angle.to_radians();
    // cos 90° is 6e-17, not 0: a vertical silo must have g_z = 0 exactly.
    let cos = if angle == 90.0 { 0.0 } else { theta.cos() };
    [g * theta.sin(), 0.0, -g * cos]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[flow]` of type `kind` (none: the default) setting `key` alone, to the value it
    /// has in `all`.
    fn one_key(all: &RawFlow, kind: Option<&str>, key: &str) -> RawFlow {
        let mut table: toml::Table = set_keys(all)
            .into_iter()
            .filter(|(k, _)| k == key)
            .collect();
        if let Some(kind) = kind {
            table.insert("type".into(), toml::Value::String(kind.into()));
        }
        toml::Value::Table(table).try_into().unwrap()
    }

    /// The keys of `all` that flow `K`'s own type has.
    fn own<K: OwnKeys>(all: &RawFlow) -> Vec<String> {
        set_keys(all)
            .into_iter()
            .map(|(key, _)| key)
            .filter(|key| one_key(all, None, key).own_keys::<K>().is_ok())
            .collect()
    }

    /// Every key of `[flow]` is some flow's own, and each flow refuses each key that is not,
    /// naming it with that flow's reason; a flow's own keys pass to its type unchanged.
    #[test]
    fn each_flow_takes_its_own_keys_and_refuses_the_others() {
        let all = RawFlow {
            kind: None,
            overburden_pressure: Some(1000.0),
            shear_rate: Some(20.0),
            normalized_curvature: Some(1.0),
            profile: Some("linear".into()),
            exponent: Some(0.5),
            length: Some(3.0),
            stabilizing_coefficient: Some(0.1),
            gravity: Some(9.81),
            angle: Some(10.0),
        };
        let every: Vec<String> = set_keys(&all).into_iter().map(|(k, _)| k).collect();
        let owners = [
            own::<controlled_velocity::ControlledVelocityKeys>(&all),
            own::<wall_driven::WallDrivenKeys>(&all),
            own::<chute::ChuteKeys>(&all),
        ];
        for key in &every {
            assert!(owners.iter().any(|o| o.contains(key)), "{key} is no flow's");
        }
        assert_eq!(owners[2], ["angle", "gravity"]);
        let refusal = |kind: &str, key: &str| -> String {
            one_key(&all, Some(kind), key)
                .resolve()
                .map(|_| String::new())
                .unwrap_or_else(|e| e.to_string())
        };
        let chute = refusal(Chute::NAME, "shear_rate");
        assert!(
            chute.contains("flow.shear_rate") && chute.contains("free surface"),
            "{chute}"
        );
        let chute = refusal(Chute::NAME, "profile");
        assert!(
            chute.contains("`flow.profile` = linear") && chute.contains("gravity alone"),
            "{chute}"
        );
        let cv = refusal(ControlledVelocity::NAME, "angle");
        assert!(
            cv.contains("`flow.angle` = 10:") && cv.contains("along −z"),
            "{cv}"
        );
        let wall = refusal(WallDriven::NAME, "stabilizing_coefficient");
        assert!(wall.contains("top wall alone"), "{wall}");
    }
}
