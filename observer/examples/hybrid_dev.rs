//! Development experiment for the hybrid estimator (temporary).
use observer::estimate::{self, Mode, Options};
use observer::log::Log;
use observer::regression::hybrid::*;
use observer::regression::{self, Sampling};
use observer::sim::scenario::{Scenario, scenario_conditions};
use observer::sim::{GenerateOptions, generate_grid};
use rayon::prelude::*;
use std::path::Path;

struct C {
    id: usize,
    truth: Vec<[f64; 3]>,
    target: Vec<[f64; 3]>,
    joints: Vec<[f64; 3]>,
    off: HybridInputs,
    cau: HybridInputs,
}

fn select(inp: &HybridInputs, idx: &[usize]) -> HybridInputs {
    let (s, j, p) = (inp.sides, inp.joints, inp.plates);
    let pick = |v: &[f64], w: usize| {
        idx.iter()
            .flat_map(|&i| v[i * w..(i + 1) * w].to_vec())
            .collect::<Vec<f64>>()
    };
    HybridInputs {
        sides: s,
        joints: j,
        plates: p,
        t: pick(&inp.t, 1),
        freq_hz: pick(&inp.freq_hz, 1),
        pitch_deg: pick(&inp.pitch_deg, 1),
        wind_mps: pick(&inp.wind_mps, 1),
        residual: pick(&inp.residual, s * j),
        q: pick(&inp.q, s * j),
        qd: pick(&inp.qd, s * j),
        dirs: pick(&inp.dirs, s * p * 6),
        cop: pick(&inp.cop, s * 3),
    }
}

fn load(dir: &Path, train: bool) -> Vec<C> {
    let man = observer::sim::Manifest::read(&dir.join("manifest.json")).unwrap();
    man.conditions
        .par_iter()
        .map(|e| {
            let log = Log::read(&dir.join(&e.file)).unwrap();
            let off = Options::offline();
            let cau = Options::causal(estimate::DEFAULT_GAIN);
            let target = estimate::estimate_log(&log, Mode::LoadCell, &off)
                .unwrap()
                .force;
            let (je, oi) = inputs_from_log(&log, &off).unwrap();
            let (_, ci) = inputs_from_log(&log, &cau).unwrap();
            let truth = regression::truth_target(&log).unwrap();
            let t = log.require("t").unwrap();
            let idx: Vec<usize> = if train {
                Sampling::default().indices(t)
            } else {
                (0..t.len()).collect()
            };
            let p = |v: &[[f64; 3]]| idx.iter().map(|&i| v[i]).collect::<Vec<_>>();
            C {
                id: e.id,
                truth: p(&truth),
                target: p(&target),
                joints: p(&je.force),
                off: select(&oi, &idx),
                cau: select(&ci, &idx),
            }
        })
        .collect()
}

fn nrmse(pred: &[[f64; 3]], truth: &[[f64; 3]], from: usize) -> ([f64; 3], [f64; 3]) {
    let mut e = [0.0; 3];
    let mut r = [0.0; 3];
    for (p, t) in pred.iter().zip(truth).skip(from) {
        for k in 0..3 {
            e[k] += (p[k] - t[k]).powi(2);
            r[k] += t[k] * t[k];
        }
    }
    ([0, 1, 2].map(|k| (e[k] / r[k]).sqrt() * 100.0), r)
}

fn main() {
    let root = Path::new("/tmp/h14");
    let model = observer::sim::aerobat_model().unwrap();
    if !root.join("damaged-wing/manifest.json").exists() {
        let s = Scenario::DAMAGED_WING;
        let mut g = GenerateOptions::from_model(&model, root.join(s.name())).unwrap();
        g.progress = false;
        g.scenario = s;
        g.seconds = 2.25;
        g.conditions = Some(scenario_conditions(&s, false));
        generate_grid(&model, &g).unwrap();
    }
    if !root.join("logs/manifest.json").exists() {
        let mut g = GenerateOptions::from_model(&model, root.join("logs")).unwrap();
        g.progress = false;
        generate_grid(&model, &g).unwrap();
        for s in Scenario::OFF_GRID {
            let mut g = GenerateOptions::from_model(&model, root.join(s.name())).unwrap();
            g.progress = false;
            g.scenario = s;
            g.seconds = 2.25;
            g.conditions = Some(scenario_conditions(&s, false));
            generate_grid(&model, &g).unwrap();
        }
        eprintln!("generated");
    }
    let args: Vec<String> = std::env::args().collect();
    let epochs: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(40);
    let t0 = std::time::Instant::now();
    let all = load(&root.join("logs"), false);
    let ids: Vec<usize> = all.iter().map(|c| c.id).collect();
    let (train_ids, test_ids) = regression::split_conditions(&ids, 0.2, 1);
    let sampling = Sampling::default();
    let mut train: Vec<C> = Vec::new();
    let mut test: Vec<C> = Vec::new();
    for c in all {
        if train_ids.contains(&c.id) {
            let t = &c.off.t;
            let idx = sampling.indices(t);
            let p = |v: &[[f64; 3]]| idx.iter().map(|&i| v[i]).collect::<Vec<_>>();
            train.push(C {
                id: c.id,
                truth: p(&c.truth),
                target: p(&c.target),
                joints: p(&c.joints),
                off: select(&c.off, &idx),
                cau: select(&c.cau, &idx),
            });
        } else if test_ids.contains(&c.id) {
            test.push(c);
        }
    }
    let scen: Vec<(String, Vec<C>)> = Scenario::OFF_GRID
        .iter()
        .map(|s| (s.name().to_string(), load(&root.join(s.name()), false)))
        .collect();
    eprintln!("loaded in {:.1}s", t0.elapsed().as_secs_f64());
    let variants: Vec<(&str, Head, InputGroups, bool)> = vec![
        ("hybrid", Head::Linear, InputGroups::HYBRID, false),
        ("hybrid_causal", Head::Linear, InputGroups::HYBRID, true),
        ("affine", Head::Affine, InputGroups::HYBRID, false),
        ("no_residual", Head::Direct, InputGroups::HYBRID, false),
        (
            "no_phase",
            Head::Linear,
            InputGroups {
                phase: false,
                ..InputGroups::HYBRID
            },
            false,
        ),
        (
            "no_cond",
            Head::Linear,
            InputGroups {
                conditions: false,
                wind: false,
                ..InputGroups::HYBRID
            },
            false,
        ),
        ("cop_corr", Head::CopCorrection, InputGroups::HYBRID, false),
        (
            "cop_corr_causal",
            Head::CopCorrection,
            InputGroups::HYBRID,
            true,
        ),
        (
            "cop_corr_nocond",
            Head::CopCorrection,
            InputGroups {
                conditions: false,
                wind: false,
                ..InputGroups::HYBRID
            },
            false,
        ),
        (
            "lin_nowind",
            Head::Linear,
            InputGroups {
                wind: false,
                ..InputGroups::HYBRID
            },
            false,
        ),
        (
            "lin_nowind_causal",
            Head::Linear,
            InputGroups {
                wind: false,
                ..InputGroups::HYBRID
            },
            true,
        ),
        (
            "cop_nowind",
            Head::CopCorrection,
            InputGroups {
                wind: false,
                ..InputGroups::HYBRID
            },
            false,
        ),
        (
            "cop_nowind_causal",
            Head::CopCorrection,
            InputGroups {
                wind: false,
                ..InputGroups::HYBRID
            },
            true,
        ),
        (
            "direct_map",
            Head::Direct,
            InputGroups {
                residual: true,
                ..InputGroups::HYBRID
            },
            false,
        ),
    ];
    let only: Option<Vec<String>> = args
        .get(2)
        .map(|s| s.split(',').map(String::from).collect());
    let warm = 1750;
    {
        let mut line = String::from("observer_joints:");
        let mut all: Vec<[f64; 3]> = vec![];
        let mut tr: Vec<[f64; 3]> = vec![];
        for c in &test {
            all.extend(c.joints.iter().skip(warm));
            tr.extend(c.truth.iter().skip(warm));
        }
        line += &format!(" nominal {:.1?}", nrmse(&all, &tr, 0).0);
        for (name, cs) in &scen {
            let mut all: Vec<[f64; 3]> = vec![];
            let mut tr: Vec<[f64; 3]> = vec![];
            for c in cs {
                all.extend(c.joints.iter().skip(warm));
                tr.extend(c.truth.iter().skip(warm));
            }
            line += &format!(" {name} {:.1?}", nrmse(&all, &tr, 0).0);
        }
        println!("{line}");
    }
    for (name, head, inputs, causal) in variants {
        if let Some(o) = &only {
            if !o.iter().any(|x| x == name) {
                continue;
            }
        }
        let mut cfg = HybridConfig::new(head, inputs);
        cfg.epochs = epochs;
        cfg.seed = 1;
        cfg.sampling = Sampling {
            downsample: 1,
            warmup_s: 0.0,
        };
        let logs: Vec<TrainingLog> = train
            .iter()
            .map(|c| TrainingLog {
                condition: c.id,
                inputs: if causal { &c.cau } else { &c.off },
                target: &c.target,
            })
            .collect();
        let t = std::time::Instant::now();
        let m = train_hybrid(&logs, &cfg, None).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let mut line = format!(
            "{name} ({secs:.1}s, loss {:.3e}):",
            m.info.loss_history.last().unwrap()
        );
        let eval = |cs: &Vec<C>| {
            let mut all: Vec<[f64; 3]> = vec![];
            let mut tr: Vec<[f64; 3]> = vec![];
            for c in cs {
                let p = m.predict(if causal { &c.cau } else { &c.off }).unwrap();
                all.extend(p.into_iter().skip(warm));
                tr.extend(c.truth.iter().skip(warm));
            }
            nrmse(&all, &tr, 0).0
        };
        line += &format!(" nominal {:.1?}", eval(&test));
        for (sname, cs) in &scen {
            line += &format!(" {sname} {:.1?}", eval(cs));
        }
        println!("{line}");
    }
}
