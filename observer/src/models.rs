//! Which compiled dynamics run a model description: the one rule that keeps the model the
//! single source of truth through every command.
//!
//! Every compiled model (`generated::NAME`) carries the file it was generated from
//! (`MODEL_JSON`) and that file's `Model::dynamics_fingerprint()` (`FINGERPRINT`), computed at
//! build time. Code that runs typed dynamics for a [`Model`] picks the compiled module whose
//! fingerprint equals the model's ([`pipeline_model`]), so a description whose masses, frames,
//! joints or coordinates differ from every compiled model is refused instead of being run with
//! other dynamics. Its `gait`, `aero`, `rig` and `sensors` sections are free to differ: they
//! are not part of the fingerprint.

use std::path::Path;

use model::{Base, Model};

use crate::Error;

/// The default of every `--model` flag.
pub const DEFAULT_MODEL: &str = "aerobat";

/// The names of every compiled model, comma-separated (for messages).
fn compiled_names() -> String {
    generated::models()
        .iter()
        .map(|m| m.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The parsed description of compiled model `name` (the embedded `generated::NAME::MODEL_JSON`).
pub fn compiled(name: &str) -> Result<Model, Error> {
    let text = generated::model_file(name).ok_or_else(|| {
        Error::Invalid(format!(
            "no compiled model '{name}' (compiled: {}); to add one, put NAME.json into models/ \
             and rebuild (`cargo build --release`)",
            compiled_names()
        ))
    })?;
    Ok(model::parse(text, &format!("models/{name}.json"))?)
}

/// The model of a command: `--model-file FILE` when given, else the compiled `--model NAME`
/// (default [`DEFAULT_MODEL`]). A file must have the dynamics of a compiled model
/// ([`compiled_match`]); with both flags, it must be that model's.
pub fn resolve(name: Option<&str>, file: Option<&Path>) -> Result<Model, Error> {
    match file {
        None => compiled(name.unwrap_or(DEFAULT_MODEL)),
        Some(path) => {
            let m = model::load(path)?;
            let matched = compiled_match(&m, &path.display().to_string())?;
            if let Some(n) = name
                && n != matched
            {
                return Err(Error::Invalid(format!(
                    "{}: --model {n} was given, but the file has the dynamics of compiled model \
                     '{matched}'",
                    path.display()
                )));
            }
            Ok(m)
        }
    }
}

/// The compiled model whose dynamics are exactly `m`'s (equal fingerprints), or an error that
/// names `source` and the model, says what differs from a compiled model of the same name, and
/// says how to compile it.
pub fn compiled_match(m: &Model, source: &str) -> Result<&'static str, Error> {
    let fp = m.dynamics_fingerprint();
    if let Some(e) = generated::model_with_fingerprint(&fp, &m.name) {
        return Ok(e.name);
    }
    let differs = match compiled(&m.name) {
        Ok(c) => format!(
            "; it differs from the compiled '{}' in {}",
            c.name,
            first_difference(m, &c)
        ),
        Err(_) => String::new(),
    };
    Err(Error::Invalid(format!(
        "{source}: model '{}': its dynamics match no compiled model (compiled: {}){differs}. \
         It is not run with other dynamics: to run it, copy it into models/ under a new name \
         (field 'name' too), rebuild (`cargo build --release`) and pass --model NAME",
        m.name,
        compiled_names()
    )))
}

/// The first field in which the dynamics of `a` and `b` differ, in words.
fn first_difference(a: &Model, b: &Model) -> String {
    if a.gravity != b.gravity {
        return format!("'gravity' ({} vs {})", a.gravity, b.gravity);
    }
    if a.base != b.base {
        return format!("'base' ({:?} vs {:?})", a.base, b.base);
    }
    if a.coordinates != b.coordinates {
        return format!("'coordinates' ({:?} vs {:?})", a.coordinates, b.coordinates);
    }
    if a.bodies.len() != b.bodies.len() {
        return format!(
            "the number of bodies ({} vs {})",
            a.bodies.len(),
            b.bodies.len()
        );
    }
    for (x, y) in a.bodies.iter().zip(&b.bodies) {
        let field = if x.name != y.name {
            "name"
        } else if x.parent != y.parent {
            "parent"
        } else if x.mass != y.mass {
            return format!("body '{}' field 'mass' ({} vs {})", x.name, x.mass, y.mass);
        } else if x.com != y.com {
            "com"
        } else if x.inertia != y.inertia {
            "inertia"
        } else if x.origin != y.origin || x.rotation != y.rotation {
            "origin"
        } else if x.joints.len() != y.joints.len()
            || x.joints.iter().zip(&y.joints).any(|(a, b)| {
                // Limits are not dynamics.
                (&a.name, a.kind, a.axis, a.coordinate) != (&b.name, b.kind, b.axis, b.coordinate)
            })
        {
            "joints"
        } else {
            continue;
        };
        return format!("body '{}' field '{field}'", x.name);
    }
    "its dynamics".into()
}

/// The compiled model that runs the rig pipeline (simulator, observer, regression) for `m`:
/// its dynamics must be a compiled model's ([`compiled_match`]) and that model must have a
/// floating base and `gait` and `aero` sections (the models of
/// [`generated::for_each_pipeline_model!`]). Errors name the model and what is missing.
pub fn pipeline_model(m: &Model) -> Result<&'static str, Error> {
    if m.base != Base::Floating {
        return Err(Error::Invalid(format!(
            "model '{}' has a fixed base: the rig pipeline (generate, observe, train, predict, \
             reproduce) needs a floating-base model (the body clamped to the load cell)",
            m.name
        )));
    }
    let name = compiled_match(m, &format!("model '{}'", m.name))?;
    if generated::pipeline_models().contains(&name) {
        return Ok(name);
    }
    let missing: Vec<&str> = [("gait", m.gait.is_none()), ("aero", m.aero.is_none())]
        .into_iter()
        .filter_map(|(s, absent)| absent.then_some(s))
        .collect();
    Err(Error::Invalid(format!(
        "model '{}' (compiled as '{name}') cannot run the rig pipeline: {}; the compiled \
         pipeline models are {}",
        m.name,
        if missing.is_empty() {
            format!(
                "its compiled file models/{name}.json has no 'gait' or no 'aero' section, and \
                 only models with both are compiled for the pipeline"
            )
        } else {
            format!("it has no {} section", missing.join(" and no "))
        },
        generated::pipeline_models().join(", ")
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_compiled_model_matches_its_own_fingerprint() {
        for e in generated::models() {
            let m = compiled(e.name).expect("embedded model parses");
            assert_eq!(
                generated::fingerprint(e.name),
                Some(&*m.dynamics_fingerprint())
            );
            assert_eq!(compiled_match(&m, "test").expect("match"), e.name);
        }
    }

    #[test]
    fn a_reweighed_model_is_refused_naming_the_field() {
        let mut m = compiled("aerobat").expect("aerobat");
        m.bodies[0].mass = 0.5;
        let e = compiled_match(&m, "heavy.json").unwrap_err().to_string();
        assert!(e.contains("heavy.json") && e.contains("'aerobat'"), "{e}");
        assert!(e.contains("body 'body' field 'mass' (0.5 vs 0.02)"), "{e}");
        assert!(
            e.contains("models/") && e.contains("cargo build --release"),
            "{e}"
        );
        assert!(pipeline_model(&m).is_err());
        // Joint limits are not dynamics: the difference is found in the next body.
        let mut m = compiled("aerobat").expect("aerobat");
        m.bodies[1].joints[0].limits = Some(model::Limits {
            lower: Some(-1.0),
            upper: Some(1.0),
            velocity: None,
            effort: None,
        });
        assert_eq!(
            compiled_match(&m, "limits.json").expect("same dynamics"),
            "aerobat"
        );
        m.bodies[2].com[0] += 1e-3;
        let e = compiled_match(&m, "x.json").unwrap_err().to_string();
        assert!(e.contains("body 'wing_L' field 'com'"), "{e}");
    }

    #[test]
    fn models_without_the_pipeline_sections_are_named() {
        let e = pipeline_model(&compiled("pendulum").expect("pendulum"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'pendulum' has a fixed base"), "{e}");
        let e = pipeline_model(&compiled("chain12").expect("chain12"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'chain12'") && e.contains("no gait"), "{e}");
        assert_eq!(
            pipeline_model(&compiled("aerobat").unwrap()).unwrap(),
            "aerobat"
        );
        assert_eq!(
            pipeline_model(&compiled("flapper").unwrap()).unwrap(),
            "flapper"
        );
    }
}
