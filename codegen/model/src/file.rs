//! The model file as serde reads it: one struct per JSON object, every one
//! `deny_unknown_fields`, so that a misspelt key is an error and not a silently used default.
//! Duplicate keys are errors too (derived structs refuse them; [`UniqueMap`] does for maps).
//! Nothing here checks values: [`crate::validate`] turns these into the [`crate::Model`].

use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;

/// The whole file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ModelFile {
    pub name: String,
    pub gravity: f64,
    pub base: BaseFile,
    pub coordinates: Vec<String>,
    pub bodies: Vec<Obj<BodyFile>>,
    #[serde(default)]
    pub description: Option<String>,
    #[serde(default)]
    pub gait: Option<Obj<crate::gait::GaitFile>>,
    #[serde(default)]
    pub aero: Option<Obj<crate::plates::AeroFile>>,
    #[serde(default)]
    pub rig: Option<Obj<crate::rig::RigFile>>,
    #[serde(default)]
    pub sensors: Option<Obj<crate::sensors::SensorsFile>>,
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum BaseFile {
    Floating,
    Fixed,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BodyFile {
    pub name: String,
    #[serde(default)]
    pub parent: Option<String>,
    #[serde(default)]
    pub origin: Option<OriginFile>,
    #[serde(default)]
    pub joints: Option<Vec<Obj<JointFile>>>,
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: InertiaFile,
}

/// `origin`: `[x, y, z]`, or `{"xyz", "rpy" | "quaternion"}`.
pub(crate) enum OriginFile {
    Offset([f64; 3]),
    Frame(OriginObject),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct OriginObject {
    #[serde(default)]
    pub xyz: Option<[f64; 3]>,
    #[serde(default)]
    pub rpy: Option<[f64; 3]>,
    #[serde(default)]
    pub quaternion: Option<[f64; 4]>,
}

/// `inertia`: `[Ixx, Iyy, Izz]` or `{"xx", "yy", "zz", "xy", "xz", "yz"}` (all six).
pub(crate) enum InertiaFile {
    Diagonal([f64; 3]),
    Full(InertiaObject),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct InertiaObject {
    pub xx: f64,
    pub yy: f64,
    pub zz: f64,
    pub xy: f64,
    pub xz: f64,
    pub yz: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct JointFile {
    pub name: String,
    #[serde(rename = "type", default)]
    pub kind: Option<JointTypeFile>,
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
    #[serde(default)]
    pub limits: Option<Obj<LimitsFile>>,
}

#[derive(Deserialize, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(crate) enum JointTypeFile {
    Revolute,
    Prismatic,
    Fixed,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LimitsFile {
    #[serde(default)]
    pub lower: Option<f64>,
    #[serde(default)]
    pub upper: Option<f64>,
    #[serde(default)]
    pub velocity: Option<f64>,
    #[serde(default)]
    pub effort: Option<f64>,
}

/// A JSON object read into `T`, and nothing else: serde's derived structs also accept an
/// array of their fields in order (`[60, 1]` for `{"natural_freq_hz": 60, "damping": 1}`),
/// which a hand-edited file should not be able to do by accident.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Obj<T>(pub T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Obj<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = T;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
                T::deserialize(de::value::MapAccessDeserializer::new(map))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData)).map(Obj)
    }
}

/// An array or an object, each read by its own type (so the object's unknown and duplicate
/// keys are reported as for any struct).
macro_rules! array_or_object {
    ($ty:ident, $array:ident, $object:ident, $objty:ty, $expecting:literal) => {
        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl<'de> Visitor<'de> for V {
                    type Value = $ty;
                    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                        f.write_str($expecting)
                    }
                    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<$ty, A::Error> {
                        Deserialize::deserialize(de::value::SeqAccessDeserializer::new(seq))
                            .map($ty::$array)
                    }
                    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<$ty, A::Error> {
                        <$objty>::deserialize(de::value::MapAccessDeserializer::new(map))
                            .map($ty::$object)
                    }
                }
                d.deserialize_any(V)
            }
        }
    };
}

array_or_object!(
    OriginFile,
    Offset,
    Frame,
    OriginObject,
    "[x, y, z] or {\"xyz\": [x, y, z], \"rpy\": [r, p, y]} or {\"xyz\": [x, y, z], \"quaternion\": [w, x, y, z]}"
);
array_or_object!(
    InertiaFile,
    Diagonal,
    Full,
    InertiaObject,
    "[Ixx, Iyy, Izz] or {\"xx\", \"yy\", \"zz\", \"xy\", \"xz\", \"yz\"}"
);

/// A JSON object read as a list of (key, value) in file order, refusing a key that appears
/// twice (serde's maps would keep the last one silently).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct UniqueMap<V>(pub Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for UniqueMap<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Vis<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Vis<V> {
            type Value = UniqueMap<V>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<UniqueMap<V>, A::Error> {
                let mut out: Vec<(String, V)> = Vec::new();
                let mut seen = std::collections::HashSet::new();
                while let Some(key) = map.next_key::<String>()? {
                    if !seen.insert(key.clone()) {
                        return Err(de::Error::custom(format_args!("duplicate key `{key}`")));
                    }
                    let value = map.next_value()?;
                    out.push((key, value));
                }
                Ok(UniqueMap(out))
            }
        }
        d.deserialize_map(Vis(std::marker::PhantomData))
    }
}

impl<V> UniqueMap<V> {
    pub fn get(&self, key: &str) -> Option<&V> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }
}
