//! An rpath to libpython for the Rust test binaries in `tests/`: without it they link the
//! shared libpython of a pyenv or venv interpreter but cannot find it when they run. The
//! extension module never gets one (the interpreter that imports it provides libpython).
//! The per-model kernels need no build step: `generated::for_each_model!` lists the models.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    // Test targets only: maturin never builds them, so the extension module has no rpath.
    let config = pyo3_build_config::get();
    if config.shared()
        && let Some(dir) = config.lib_dir()
    {
        println!("cargo:rustc-link-arg-tests=-Wl,-rpath,{dir}");
    }
}
