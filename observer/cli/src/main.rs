//! `aerobat`: dynamics, observation, regression and the paper's study from one command line.
#![forbid(unsafe_code)]

use aerobat_cli::cli;
use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "aerobat",
    version,
    about = "Aerodynamic force estimation for morphing-wing flying robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the whole study of the paper: generate, observe, train, evaluate, report.
    Reproduce(cli::reproduce::Args),
    /// Evaluate M, C, G of a model for JSON-lines states read from stdin.
    Dynamics(cli::dynamics::Args),
    /// Run the generator on any model file and write the source and a report.
    Codegen(cli::codegen::Args),
    /// Benchmark the compiled dynamics against the numeric reference; prints JSON.
    Bench(cli::bench::Args),
    /// Simulate the rig over the condition grid and write one log per condition.
    Generate(cli::generate::Args),
    /// Run the momentum observer over a log.
    Observe(cli::observe::Args),
    /// Train the MLP force regression on a directory of logs.
    Train(cli::train::Args),
    /// Predict forces for a log with a trained MLP.
    Predict(cli::predict::Args),
    /// Convert a URDF robot description into a model file.
    Import(cli::import::Args),
    /// Write a model file as URDF or MJCF (for Pinocchio, MuJoCo).
    Export(cli::export::Args),
}

fn main() {
    let cli = Cli::parse();
    // Ctrl-C: delete the temporary files of the writes in flight, so that an interrupted run
    // leaves no hidden partial files (the targets themselves are untouched until a rename).
    if let Err(e) = ctrlc::set_handler(|| {
        observer::output::remove_live_temporaries();
        eprintln!("interrupted");
        std::process::exit(130);
    }) {
        eprintln!("warning: no Ctrl-C handler ({e}); an interrupt may leave temporary files");
    }
    let result = match cli.command {
        Command::Reproduce(a) => cli::reproduce::run(a),
        Command::Dynamics(a) => cli::dynamics::run(a),
        Command::Codegen(a) => cli::codegen::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Generate(a) => cli::generate::run(a),
        Command::Observe(a) => cli::observe::run(a),
        Command::Train(a) => cli::train::run(a),
        Command::Predict(a) => cli::predict::run(a),
        Command::Import(a) => cli::import::run(a),
        Command::Export(a) => cli::export::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
