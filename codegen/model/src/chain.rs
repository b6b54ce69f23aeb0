//! The floating chain of the scaling study: a base and n − 1 links of one revolute joint each,
//! with axes cycling y, x, z and masses and centres of mass that vary from link to link (the
//! masses repeat every 50 links, so that any length stays valid). The README's scaling table
//! and the generator's tests use it.

use crate::{Model, ModelError};

/// The floating chain of `n` bodies (named `chain{n}`); `n` counts the base.
pub fn floating_chain(n: usize) -> Result<Model, ModelError> {
    let axes = [[0, 1, 0], [1, 0, 0], [0, 0, 1]];
    let mut bodies = vec![serde_json::json!({
        "name": "base", "mass": 0.5, "com": [0, 0, 0], "inertia": [0.002, 0.003, 0.004]
    })];
    let mut coords = Vec::new();
    for k in 1..n {
        let parent = if k == 1 {
            "base".to_string()
        } else {
            format!("link{}", k - 1)
        };
        coords.push(format!("j{k}"));
        bodies.push(serde_json::json!({
            "name": format!("link{k}"), "parent": parent,
            "origin": [if k == 1 { 0.05 } else { 0.1 }, 0, 0],
            "joints": [{"name": format!("j{k}"), "axis": axes[(k - 1) % 3]}],
            "mass": 0.2 - 0.002 * (k % 50) as f64, "com": [0.05, 0.002 * (k % 5) as f64, 0],
            "inertia": [0.0002, 0.0006, 0.0006]
        }));
    }
    let m = serde_json::json!({
        "name": format!("chain{n}"), "gravity": 9.81, "base": "floating",
        "coordinates": coords, "bodies": bodies
    });
    crate::parse(&m.to_string(), &format!("<chain{n}>"))
}

#[cfg(test)]
mod tests {
    #[test]
    fn chain_has_n_bodies_and_n_minus_one_joints() {
        let m = super::floating_chain(5).expect("valid chain");
        assert_eq!(m.bodies.len(), 5);
        assert_eq!(m.nj(), 4);
        assert_eq!(m.nv(), 10);
    }
}
