//! Named presets of plain-data specs ([`crate::render::CameraPreset`],
//! [`crate::physics::EmbodimentPreset`]): the one rule by which a preset's name parses and
//! stands in for its spec's numbers wherever the spec is read from JSON.

use serde::Deserialize;
use serde::de::DeserializeOwned;

/// A closed set of named specs.
pub trait Preset: Copy + 'static {
    /// What the presets stand for.
    type Spec: DeserializeOwned;
    /// What a preset names, for messages (`"camera"`).
    const WHAT: &'static str;
    const ALL: &'static [Self];

    fn name(self) -> &'static str;

    /// The preset's numbers.
    fn spec(self) -> Self::Spec;

    /// Parses a preset's name; the error lists the names.
    fn parse(name: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .copied()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
                format!(
                    "unknown {} preset {name:?} (presets: {})",
                    Self::WHAT,
                    names.join(", ")
                )
            })
    }
}

/// Deserializes `P`'s spec from its numbers or a preset's name.
pub fn spec_or_preset<'de, P: Preset, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<P::Spec, D::Error> {
    struct Visit<P>(std::marker::PhantomData<P>);
    impl<'de, P: Preset> serde::de::Visitor<'de> for Visit<P> {
        type Value = P::Spec;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(f, "a {} preset's name or a {} object", P::WHAT, P::WHAT)
        }
        fn visit_str<E: serde::de::Error>(self, name: &str) -> Result<P::Spec, E> {
            P::parse(name).map(P::spec).map_err(E::custom)
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<P::Spec, A::Error> {
            P::Spec::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    d.deserialize_any(Visit::<P>(std::marker::PhantomData))
}

/// The same for an optional spec (`null` or absent: none).
pub fn opt_spec_or_preset<'de, P: Preset, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<P::Spec>, D::Error> {
    struct Wrap<P: Preset>(P::Spec);
    impl<'de, P: Preset> Deserialize<'de> for Wrap<P> {
        fn deserialize<D2: serde::Deserializer<'de>>(d: D2) -> Result<Self, D2::Error> {
            spec_or_preset::<P, D2>(d).map(Wrap)
        }
    }
    Ok(Option::<Wrap<P>>::deserialize(d)?.map(|w| w.0))
}
