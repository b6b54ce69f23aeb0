//! `aerobat dynamics`: M, C, G of a model for JSON-lines states read from stdin.
//!
//! Input, one JSON object per line: `{"R": [9, row-major], "p": [3], "theta": [NJ],
//! "v": [6 + NJ]}` for a floating base, `{"theta": [NJ], "v": [NJ]}` for a fixed one.
//! Output, one line per accepted input: `{"M": [[…]], "C": [[…]], "G": […]}`; serde_json prints
//! the shortest decimal that parses back to the same f64, so the numbers round-trip exactly.
//! A rejected line is reported on stderr with its line number; the other lines still run and
//! the command exits non-zero at the end.

use super::CliResult;
use crate::engine::Engine;
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::PathBuf;

/// Arguments of `aerobat dynamics`.
#[derive(clap::Args, Debug)]
#[group(required = true, multiple = false)]
pub struct Args {
    /// Built-in model (compiled code), e.g. `aerobat`.
    #[arg(long, group = "source")]
    pub model: Option<String>,
    /// Any model file, evaluated by the numeric reference (no compilation).
    #[arg(long, group = "source")]
    pub model_file: Option<PathBuf>,
}

/// One input line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    #[serde(rename = "R")]
    rotation: Option<Vec<f64>>,
    p: Option<Vec<f64>>,
    theta: Vec<f64>,
    v: Vec<f64>,
}

/// Runs `aerobat dynamics`.
pub fn run(args: Args) -> CliResult {
    let mut engine = match (&args.model, &args.model_file) {
        (Some(name), _) => Engine::compiled(name)?,
        (None, Some(path)) => {
            let model = model::load(path)?;
            for w in &model.warnings {
                eprintln!("warning: {w}");
            }
            Engine::interpreted(&model)
        }
        (None, None) => return Err("give --model NAME or --model-file FILE".into()),
    };
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let (rejected, total) = process(&mut engine, stdin.lock(), &mut out, &mut std::io::stderr())?;
    out.flush()?;
    if rejected > 0 {
        return Err(format!("{rejected} of {total} input lines rejected").into());
    }
    Ok(())
}

/// Processes every line of `input`, writing results to `out` and per-line errors to `err`.
/// Returns (rejected, total non-blank lines).
pub fn process(
    engine: &mut Engine,
    input: impl BufRead,
    out: &mut impl Write,
    err: &mut impl Write,
) -> Result<(usize, usize), std::io::Error> {
    let (nv, nq) = (engine.nv(), engine.nq());
    let mut q = vec![0.0; nq];
    let (mut m, mut c, mut g) = (vec![0.0; nv * nv], vec![0.0; nv * nv], vec![0.0; nv]);
    let (mut rejected, mut total) = (0, 0);
    for (k, line) in input.lines().enumerate() {
        let number = k + 1;
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        total += 1;
        let result = parse_line(engine, &line, &mut q).and_then(|v| {
            if engine.evaluate(&q, &v, &mut m, &mut c, &mut g) {
                // Finite inputs can still overflow (v = 1.7e308, a huge gravity): JSON would
                // print that as null, so it is an error of this line instead.
                for (name, x) in [("M", &m), ("C", &c), ("G", &g)] {
                    if let Some(i) = x.iter().position(|y| !y.is_finite()) {
                        return Err(format!(
                            "result {name}[{i}] is not finite ({}): the input overflows f64",
                            x[i]
                        ));
                    }
                }
                Ok(())
            } else {
                Err("internal error: the engine refused the input sizes".to_string())
            }
        });
        match result {
            Ok(()) => {
                let line = Output {
                    m: rows(&m, nv),
                    c: rows(&c, nv),
                    g: &g,
                };
                serde_json::to_writer(&mut *out, &line)?;
                writeln!(out)?;
            }
            Err(e) => {
                rejected += 1;
                writeln!(err, "stdin line {number}: {e}")?;
            }
        }
    }
    Ok((rejected, total))
}

/// One output line, keys in the order M, C, G.
#[derive(Serialize)]
struct Output<'a> {
    #[serde(rename = "M")]
    m: Vec<&'a [f64]>,
    #[serde(rename = "C")]
    c: Vec<&'a [f64]>,
    #[serde(rename = "G")]
    g: &'a [f64],
}

fn rows(a: &[f64], n: usize) -> Vec<&[f64]> {
    a.chunks(n).collect()
}

/// Parses and validates one line into the configuration slice `q`; returns v.
fn parse_line(engine: &Engine, line: &str, q: &mut [f64]) -> Result<Vec<f64>, String> {
    let input: Input =
        serde_json::from_str(line).map_err(|e| format!("column {}: {e}", e.column()))?;
    let (nj, nv) = (engine.nj(), engine.nv());
    let check = |field: &str, x: &[f64], n: usize| -> Result<(), String> {
        if x.len() != n {
            return Err(format!(
                "field '{field}': expected {n} numbers, got {}",
                x.len()
            ));
        }
        Ok(())
    };
    check("theta", &input.theta, nj)?;
    check("v", &input.v, nv)?;
    if engine.floating() {
        let r = input
            .rotation
            .ok_or("field 'R': missing (floating-base model needs R, p, theta, v)")?;
        let p = input
            .p
            .ok_or("field 'p': missing (floating-base model needs R, p, theta, v)")?;
        check("R", &r, 9)?;
        check("p", &p, 3)?;
        let rm = nalgebra::Matrix3::from_row_slice(&r);
        rbd::kinematics::check_rotation(&rm).map_err(|e| format!("field 'R': {e}"))?;
        q[..9].copy_from_slice(&r);
        q[9..12].copy_from_slice(&p);
        q[12..].copy_from_slice(&input.theta);
    } else {
        if input.rotation.is_some() || input.p.is_some() {
            return Err(
                "fields 'R'/'p' given for a fixed-base model (it takes theta and v only)".into(),
            );
        }
        q.copy_from_slice(&input.theta);
    }
    Ok(input.v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn engine(name: &str) -> Engine {
        let path = format!("{}/../../models/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let m = model::load(std::path::Path::new(&path)).expect("model");
        Engine::interpreted(&m)
    }

    fn run_lines(e: &mut Engine, text: &str) -> (usize, usize, String, String) {
        let (mut out, mut err) = (Vec::new(), Vec::new());
        let (bad, total) = process(e, text.as_bytes(), &mut out, &mut err).expect("io");
        (
            bad,
            total,
            String::from_utf8(out).expect("utf8"),
            String::from_utf8(err).expect("utf8"),
        )
    }

    #[test]
    fn fixed_base_line_and_errors() {
        let mut e = engine("double_pendulum");
        let text = "{\"theta\":[0.3,-0.2],\"v\":[1,2]}\n\n{\"theta\":[1],\"v\":[1,2]}\nnot json\n{\"theta\":[0,0],\"v\":[0,0],\"x\":1}\n";
        let (bad, total, out, err) = run_lines(&mut e, text);
        assert_eq!((bad, total), (3, 4));
        assert_eq!(out.lines().count(), 1);
        assert!(err.contains("stdin line 3: field 'theta'"), "{err}");
        assert!(err.contains("stdin line 4:"), "{err}");
        assert!(err.contains("stdin line 5:"), "{err}");
        let v: serde_json::Value = serde_json::from_str(out.trim()).expect("json");
        assert_eq!(v["M"].as_array().map(Vec::len), Some(2));
        assert_eq!(v["G"].as_array().map(Vec::len), Some(2));
    }

    #[test]
    fn floating_base_round_trips_and_rejects_bad_rotation() {
        let mut e = engine("aerobat");
        let th = "[0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8]";
        let v = "[1,2,3,4,5,6,7,8,9,10,11,12,13,14]";
        let good = format!("{{\"R\":[1,0,0,0,1,0,0,0,1],\"p\":[0,0,1],\"theta\":{th},\"v\":{v}}}");
        let bad_r = format!("{{\"R\":[2,0,0,0,1,0,0,0,1],\"p\":[0,0,1],\"theta\":{th},\"v\":{v}}}");
        let no_p = format!("{{\"R\":[1,0,0,0,1,0,0,0,1],\"theta\":{th},\"v\":{v}}}");
        let (bad, total, out, err) = run_lines(&mut e, &format!("{good}\n{bad_r}\n{no_p}\n"));
        assert_eq!((bad, total), (2, 3));
        assert!(err.contains("stdin line 2: field 'R'"), "{err}");
        assert!(err.contains("stdin line 3: field 'p'"), "{err}");
        // Numbers round-trip: parse the printed text with Rust's exact float parser (serde_json's
        // default parser may be off by one ulp) and compare bit for bit.
        let mut q = vec![1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 1.];
        q.extend([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]);
        let vv: Vec<f64> = (1..=14).map(f64::from).collect();
        let (mut m, mut c, mut g) = (vec![0.0; 196], vec![0.0; 196], vec![0.0; 14]);
        assert!(e.evaluate(&q, &vv, &mut m, &mut c, &mut g));
        let line = out.trim();
        let section = |key: &str, next: &str| -> Vec<f64> {
            let start = line.find(key).expect("key") + key.len();
            let end = if next.is_empty() {
                line.len()
            } else {
                line.find(next).expect("key")
            };
            line[start..end]
                .split(|ch: char| !(ch.is_ascii_digit() || "+-.eE".contains(ch)))
                .filter(|t| !t.is_empty())
                .map(|t| t.parse::<f64>().expect("number"))
                .collect()
        };
        assert!(line.starts_with("{\"M\":[["), "{line}");
        assert_eq!(section("\"M\":", "\"C\":"), m);
        assert_eq!(section("\"C\":", "\"G\":"), c);
        assert_eq!(section("\"G\":", ""), g);
    }
}
