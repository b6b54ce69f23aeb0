//! `aerobat import FILE.urdf --base fixed|floating [--name NAME] --out FILE.json`: a URDF robot
//! description as a model file (see the `urdf_io` crate for what is read and how).
//!
//! Renames, merges and warnings go to stderr; the output is written atomically and never over
//! the input. Drop the result into `models/` and rebuild to compile it.

use super::CliResult;
use std::path::PathBuf;

/// `--base`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseArg {
    /// The root link is welded to the world.
    Fixed,
    /// The root link is free in space (6 extra velocity coordinates).
    Floating,
}

/// Arguments of `aerobat import`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// URDF file (at most 8 MiB, 1000 links, 1000 joints).
    pub file: PathBuf,
    /// Whether the root link is fixed or floating.
    #[arg(long, value_enum)]
    pub base: BaseArg,
    /// Model name (a safe identifier); default: the robot's name, sanitized.
    #[arg(long)]
    pub name: Option<String>,
    /// Gravity magnitude in m/s² (URDF has none).
    #[arg(long, default_value_t = 9.81)]
    pub gravity: f64,
    /// Coordinate order, comma-separated (the imported joint names, each once); default:
    /// depth-first order.
    #[arg(long, value_delimiter = ',')]
    pub coordinates: Option<Vec<String>>,
    /// Output model file (JSON); `-` for stdout.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `aerobat import`.
pub fn run(args: Args) -> CliResult {
    let file = args.file.display().to_string();
    let meta = std::fs::metadata(&args.file).map_err(|e| format!("{file}: cannot read: {e}"))?;
    if meta.len() > urdf_io::MAX_FILE_BYTES as u64 {
        return Err(format!(
            "{file}: {} bytes exceed the limit of {} bytes for a URDF file",
            meta.len(),
            urdf_io::MAX_FILE_BYTES
        )
        .into());
    }
    let text =
        std::fs::read_to_string(&args.file).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let options = urdf_io::Options {
        base: match args.base {
            BaseArg::Fixed => model::Base::Fixed,
            BaseArg::Floating => model::Base::Floating,
        },
        name: args.name,
        gravity: args.gravity,
        coordinates: args.coordinates,
    };
    let imported = urdf_io::import(&text, &file, &options)?;
    for n in &imported.notices {
        eprintln!("{n}");
    }
    observer::output::ensure_not_input(&args.out, &[&args.file])?;
    observer::output::write_atomic(&args.out, imported.json.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    let m = &imported.model;
    eprintln!(
        "{}: model '{}', {} base, {} bodies, {} coordinates ({}), nv = {}",
        args.out.display(),
        m.name,
        if m.base == model::Base::Floating {
            "floating"
        } else {
            "fixed"
        },
        m.bodies.len(),
        m.nj(),
        m.coordinates.join(", "),
        m.nv()
    );
    Ok(())
}
