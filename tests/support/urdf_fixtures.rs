// The URDF fixtures of tests/urdf/ and the base that models/ imports each with: one list for
// the importer's tests (`codegen/urdf/tests/import.rs`) and the end-to-end ones
// (`observer/cli/tests/urdf.rs`). Included with `include!` by crates two levels below the
// repository root; it needs `model::Base` and `std::path::PathBuf` in scope.

/// The repository root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The fixtures (`tests/urdf/NAME.urdf`, model `urdf_NAME` in models/) and their bases.
const FIXTURES: &[(&str, Base)] = &[
    ("double_pendulum", Base::Fixed),
    ("quadruped", Base::Floating),
    ("cart_pole", Base::Fixed),
    ("fixed_merge", Base::Fixed),
    ("mimic", Base::Fixed),
];
