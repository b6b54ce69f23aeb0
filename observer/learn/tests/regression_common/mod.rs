//! Synthetic logs shaped like the rig's (observer/doc/DESIGN.md §6), shared by the regression tests.
#![allow(dead_code)]

use std::f64::consts::TAU;
use std::path::Path;

use observer::log::Log;

/// A synthetic rig condition.
#[derive(Clone, Copy, Debug)]
pub struct Cond {
    pub id: usize,
    pub freq_hz: f64,
    pub wind_mps: f64,
    pub pitch_deg: f64,
}

/// The condition grid (f × wind × pitch), ids in order.
pub fn grid(freqs: &[f64], winds: &[f64], pitches: &[f64]) -> Vec<Cond> {
    let mut out = Vec::new();
    for &freq_hz in freqs {
        for &wind_mps in winds {
            for &pitch_deg in pitches {
                out.push(Cond {
                    id: out.len(),
                    freq_hz,
                    wind_mps,
                    pitch_deg,
                });
            }
        }
    }
    out
}

/// A smooth, phase-dependent "aerodynamic force" that differs between down- and upstroke.
pub fn force(c: &Cond, t: f64) -> [f64; 3] {
    let phi = TAU * c.freq_hz * t;
    let a = c.freq_hz * c.freq_hz * 0.01;
    let p = c.pitch_deg.to_radians();
    [
        a * (0.3 * phi.sin() + 0.1 * (2.0 * phi).cos()) + 0.02 * c.wind_mps * c.wind_mps,
        0.01 * a * (phi + 0.3).sin() * p.cos(),
        a * (phi.cos() + 0.4 * (2.0 * phi + 0.5).sin()) * (1.0 + 0.5 * p.sin()) + 0.05 * c.wind_mps,
    ]
}

/// A log of `n` samples at `rate_hz` with the condition and truth columns (targets in
/// `aero_*`), the plunge angles of the gait and a shuffled column order.
pub fn log(c: &Cond, n: usize, rate_hz: f64) -> Log {
    let t: Vec<f64> = (0..n).map(|i| i as f64 / rate_hz).collect();
    let theta = |ti: f64| -0.40 + 0.94 * (TAU * c.freq_hz * ti + 2.40).sin();
    let f: Vec<[f64; 3]> = t.iter().map(|&ti| force(c, ti)).collect();
    Log::from_columns(vec![
        ("aero_fz".into(), f.iter().map(|v| v[2]).collect()),
        ("q_p_L".into(), t.iter().map(|&ti| theta(ti)).collect()),
        ("pitch_deg".into(), vec![c.pitch_deg; n]),
        ("t".into(), t.clone()),
        ("freq_hz".into(), vec![c.freq_hz; n]),
        ("aero_fx".into(), f.iter().map(|v| v[0]).collect()),
        ("wind_mps".into(), vec![c.wind_mps; n]),
        ("q_p_R".into(), t.iter().map(|&ti| theta(ti)).collect()),
        ("aero_fy".into(), f.iter().map(|v| v[1]).collect()),
        ("extra".into(), vec![1.0; n]),
    ])
    .expect("synthetic log is valid")
}

/// Writes one log per condition and a manifest into `dir`.
pub fn write_dir(dir: &Path, conds: &[Cond], n: usize, rate_hz: f64) {
    std::fs::create_dir_all(dir).expect("create dir");
    let mut entries = Vec::new();
    for c in conds {
        let file = format!("cond_{:03}.csv", c.id);
        log(c, n, rate_hz)
            .write_atomic(&dir.join(&file))
            .expect("write log");
        entries.push(format!(
            "{{\"id\":{},\"file\":\"{file}\",\"freq_hz\":{},\"wind_mps\":{},\"pitch_deg\":{},\"samples\":{n}}}",
            c.id, c.freq_hz, c.wind_mps, c.pitch_deg
        ));
    }
    let manifest = format!("{{\"conditions\":[{}]}}", entries.join(","));
    std::fs::write(dir.join("manifest.json"), manifest).expect("write manifest");
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("aerobat-regression-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}
