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

use chute::ChuteKeys;
use controlled_velocity::ControlledVelocityKeys;
use wall_driven::WallDrivenKeys;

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

/// The field names serde gives type `T`: a deserializer that is asked for a struct, keeps
/// the names it is told and returns nothing, so that a flow's keys are written once, as
/// its type's fields.
fn field_names<T: DeserializeOwned>() -> &'static [&'static str] {
    use serde::de::{Error, Visitor};
    struct FieldNames<'a>(&'a mut &'static [&'static str]);
    impl<'de> serde::Deserializer<'de> for FieldNames<'_> {
        type Error = serde::de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(Self::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = fields;
            Err(Self::Error::custom("only the field names were asked for"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(FieldNames(&mut fields));
    fields
}

/// Every flow's keys of `[flow]`, `type` aside.
fn every_flow_key() -> impl Iterator<Item = &'static str> {
    [
        field_names::<ControlledVelocityKeys>(),
        field_names::<WallDrivenKeys>(),
        field_names::<ChuteKeys>(),
    ]
    .into_iter()
    .flatten()
    .copied()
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
    /// The keys of `[flow]` as those of flow `K`: a key of another flow is refused with the
    /// reason `K` gives, a key of no flow as unknown, and a value of the wrong type naming
    /// its key.
    fn own_keys<K: OwnKeys>(&self) -> Result<K, ScenarioError> {
        let own = field_names::<K>();
        for (key, value) in &self.keys {
            let field = format!("flow.{key}");
            if !own.contains(&key.as_str()) {
                let reason = if every_flow_key().any(|k| k == key) {
                    K::foreign(key)
                } else {
                    format!(
                        "an unknown key; a {} flow's keys are {}",
                        K::NAME,
                        own.join(", ")
                    )
                };
                return Err(ScenarioError::invalid(&field, shown(value), reason));
            }
            let alone = toml::Table::from_iter([(key.clone(), value.clone())]);
            if let Err(e) = toml::Value::Table(alone).try_into::<K>() {
                return Err(ScenarioError::invalid(&field, shown(value), e.message()));
            }
        }
        Ok(toml::Value::Table(self.keys.clone())
            .try_into::<K>()
            .expect("each key was accepted alone"))
    }

    /// `[flow]` written out from flow `K`'s own keys.
    pub(crate) fn of<K: OwnKeys>(keys: &K) -> RawFlow {
        RawFlow {
            kind: Some(K::NAME.into()),
            keys: toml::Table::try_from(keys).expect("a flow's keys serialize"),
        }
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
    use controlled_velocity::PROFILE_KEYS;

    /// `[flow]` of type `kind` setting `key` alone to `value`.
    fn one_key(kind: &str, key: &str, value: toml::Value) -> RawFlow {
        RawFlow {
            kind: Some(kind.into()),
            keys: toml::Table::from_iter([(key.to_string(), value)]),
        }
    }

    /// Why flow `kind` refuses `key` = `value`, or "" where it takes it.
    fn refusal(kind: &str, key: &str, value: impl Into<toml::Value>) -> String {
        one_key(kind, key, value.into())
            .resolve()
            .map(|_| String::new())
            .unwrap_or_else(|e| e.to_string())
    }

    /// Each flow's keys are its type's fields; each flow refuses the other flows' keys with
    /// its own reason, a key of no flow as unknown, and a value of the wrong type by its key.
    #[test]
    fn each_flow_takes_its_own_keys_and_refuses_the_others() {
        assert_eq!(field_names::<ChuteKeys>(), ["gravity", "angle"]);
        assert_eq!(
            field_names::<WallDrivenKeys>(),
            ["overburden_pressure", "shear_rate", "gravity", "angle"]
        );
        for key in PROFILE_KEYS {
            assert!(field_names::<ControlledVelocityKeys>().contains(&key));
        }
        assert_eq!(refusal(WallDriven::NAME, "angle", 10.0), "");
        let chute = refusal(Chute::NAME, "shear_rate", 20.0);
        assert!(
            chute.contains("flow.shear_rate") && chute.contains("free surface"),
            "{chute}"
        );
        let chute = refusal(Chute::NAME, "profile", "linear");
        assert!(
            chute.contains("`flow.profile` = linear") && chute.contains("gravity alone"),
            "{chute}"
        );
        let cv = refusal(ControlledVelocity::NAME, "angle", 10.0);
        assert!(
            cv.contains("`flow.angle` = 10:") && cv.contains("along −z"),
            "{cv}"
        );
        let wall = refusal(WallDriven::NAME, "stabilizing_coefficient", 0.1);
        assert!(wall.contains("top wall alone"), "{wall}");
        let typo = refusal(WallDriven::NAME, "shear_rat", 20.0);
        assert!(
            typo.contains("`flow.shear_rat` = 20") && typo.contains("an unknown key"),
            "{typo}"
        );
        let text = refusal(ControlledVelocity::NAME, "shear_rate", "fast");
        assert!(
            text.contains("`flow.shear_rate` = fast") && text.contains("invalid type"),
            "{text}"
        );
    }
}
