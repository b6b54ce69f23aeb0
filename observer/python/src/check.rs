//! Validation of the arrays of a dynamics call (no Python here): argument count, shapes,
//! finite values and rotations, with the messages of `aerobat dynamics`.
//!
//! The CLI reports `stdin line N: field 'X': …` for a JSON line; here a state of a batch is
//! `state i: field 'X': …` (i 0-based, as numpy indexes it) and a single state has no prefix.
//! JSON has no NaN or infinity, so the CLI never sees them; an array can hold them and gets
//! `field 'X': entry k is not finite (NaN)`.

use crate::kernels::{Batch, Function};

/// Tolerance on max |RᵀR − I| and |det R − 1|, the same as `aerobat dynamics`.
pub use rbd::kinematics::ROTATION_TOLERANCE;

/// What validation needs to know of a model.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    /// Model name (for messages).
    pub name: &'static str,
    /// Floating base: the state is (R, p, theta, v); fixed: (theta, v).
    pub floating: bool,
    /// Number of joint coordinates.
    pub nj: usize,
    /// Number of generalized velocities.
    pub nv: usize,
}

/// One input array, already known to be a C-contiguous float64 array.
#[derive(Clone, Copy, Debug)]
pub struct Input<'a> {
    /// Its shape.
    pub shape: &'a [usize],
    /// Its values in C order.
    pub data: &'a [f64],
}

/// A validated call: the batch, and `Some(n)` for a batch of n states or None for one state.
pub type Validated<'a> = (Batch<'a>, Option<usize>);

/// Field names of `f`'s arguments for this model, in order.
pub fn fields(model: &Shape, f: Function) -> &'static [&'static str] {
    match (model.floating, f.needs_velocity()) {
        (true, true) => &["R", "p", "theta", "v"],
        (true, false) => &["R", "p", "theta"],
        (false, true) => &["theta", "v"],
        (false, false) => &["theta"],
    }
}

fn per_state(model: &Shape, field: &str) -> Vec<usize> {
    match field {
        "R" => vec![3, 3],
        "p" => vec![3],
        "theta" => vec![model.nj],
        _ => vec![model.nv],
    }
}

/// Formats a shape the way Python prints a tuple: `(3,)`, `(5, 3, 3)`.
pub fn tuple(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// Checks the number of arrays given to `f` (before any array is looked at).
pub fn count(model: &Shape, f: Function, given: usize) -> Result<(), String> {
    let names = fields(model, f);
    if given == names.len() {
        return Ok(());
    }
    let list = names.join(", ");
    if model.floating && given + 2 == names.len() {
        return Err(format!(
            "field 'R': missing (floating-base model needs {list})"
        ));
    }
    if !model.floating && given == names.len() + 2 {
        return Err(format!(
            "fields 'R'/'p' given for a fixed-base model (it takes {} only)",
            names.join(" and ")
        ));
    }
    let base = if model.floating { "floating" } else { "fixed" };
    Err(format!(
        "{}() of {base}-base model '{}' takes ({list}), got {given} arrays",
        f.name(),
        model.name
    ))
}

/// Validates the arrays of `f` (one per entry of [`fields`], in order) into a batch.
pub fn validate<'a>(
    model: &Shape,
    f: Function,
    inputs: &[Input<'a>],
) -> Result<Validated<'a>, String> {
    count(model, f, inputs.len())?;
    let names = fields(model, f);
    // The first array decides between one state and a batch.
    let first = per_state(model, names[0]);
    let n = if inputs[0].shape.len() == first.len() {
        None
    } else if inputs[0].shape.len() == first.len() + 1 {
        Some(inputs[0].shape[0])
    } else {
        let dims: Vec<String> = first.iter().map(usize::to_string).collect();
        let batch = format!("(N, {})", dims.join(", "));
        return Err(format!(
            "field '{}': expected shape {} (one state) or {batch} (a batch), got {}",
            names[0],
            tuple(&first),
            tuple(inputs[0].shape)
        ));
    };
    for (name, input) in names.iter().zip(inputs) {
        let one = per_state(model, name);
        let want: Vec<usize> = match n {
            None => one.clone(),
            Some(n) => std::iter::once(n).chain(one.iter().copied()).collect(),
        };
        if input.shape != want.as_slice() {
            return Err(match n {
                // The CLI's message for a vector of the wrong length.
                None if one.len() == 1 && input.shape.len() == 1 => format!(
                    "field '{name}': expected {} numbers, got {}",
                    one[0], input.shape[0]
                ),
                None => format!(
                    "field '{name}': expected shape {} (one state, as {} is), got {}",
                    tuple(&want),
                    names[0],
                    tuple(input.shape)
                ),
                Some(n) => format!(
                    "field '{name}': expected shape {} (a batch of {n} states, as {} is), got {}",
                    tuple(&want),
                    names[0],
                    tuple(input.shape)
                ),
            });
        }
        let size: usize = one.iter().product();
        if let Some(k) = input.data.iter().position(|x| !x.is_finite()) {
            let (state, entry) = (k / size.max(1), k % size.max(1));
            let entry = if *name == "R" {
                format!("({}, {})", entry / 3, entry % 3)
            } else {
                entry.to_string()
            };
            return Err(format!(
                "{}field '{name}': entry {entry} is not finite ({})",
                prefix(n, state),
                input.data[k]
            ));
        }
    }
    let count = n.unwrap_or(1);
    let (rotation, position, rest) = if model.floating {
        (inputs[0].data, inputs[1].data, &inputs[2..])
    } else {
        (&[][..], &[][..], inputs)
    };
    if model.floating {
        for (i, r) in rotation.chunks_exact(9).enumerate() {
            check_rotation(r).map_err(|e| format!("{}{e}", prefix(n, i)))?;
        }
    }
    let batch = Batch {
        n: count,
        rotation,
        position,
        theta: rest[0].data,
        velocity: rest.get(1).map_or(&[][..], |v| v.data),
    };
    Ok((batch, n))
}

fn prefix(n: Option<usize>, state: usize) -> String {
    match n {
        Some(_) => format!("state {state}: "),
        None => String::new(),
    }
}

/// The CLI's rotation test ([`rbd::kinematics::check_rotation`]) on one row-major R.
pub fn check_rotation(r: &[f64]) -> Result<(), String> {
    rbd::kinematics::check_rotation(&nalgebra::Matrix3::from_row_slice(r))
        .map_err(|e| format!("field 'R': {e}"))
}
