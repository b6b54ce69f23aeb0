//! Stage 5: per-function optimization and scheduling.
//!
//! Hash-consing in [`crate::expr`] already merges every repeated subexpression
//! across all outputs of a function (they live in one arena). This stage
//! removes dead code: it keeps only the nodes reachable from one function's
//! outputs, in topological order, decides which negations fold into
//! subtractions, and counts the operations that will be emitted.

use crate::expr::{Arena, Id, Node};
use serde::Serialize;

/// Operation counts of one emitted function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct OpCounts {
    /// Additions and subtractions.
    pub adds: usize,
    /// Multiplications.
    pub muls: usize,
    /// Stand-alone negations (most fold into subtractions and cost nothing).
    pub negs: usize,
    /// `sin_cos` evaluations (one per joint angle used; each yields both sin and cos).
    pub trig: usize,
}

impl OpCounts {
    /// adds + muls + negs (trig reported separately).
    pub fn total(&self) -> usize {
        self.adds + self.muls + self.negs
    }
}

/// A scheduled function: what to emit, in order.
#[derive(Clone, Debug)]
pub struct Program {
    /// Output ids, in output order.
    pub roots: Vec<Id>,
    /// Interior nodes (Add, Mul, emitted Neg) to emit as `let`s, in topological order.
    pub lets: Vec<Id>,
    /// Negations folded into their users as subtractions (not emitted).
    pub folded_neg: Vec<bool>,
    /// Input variables used (variable indices), ascending.
    pub vars: Vec<u32>,
    /// Variables whose sin/cos are needed, ascending.
    pub trig_vars: Vec<u32>,
    /// Constant nodes referenced, ascending.
    pub consts: Vec<Id>,
    /// Operation counts of the emitted code.
    pub counts: OpCounts,
}

/// Dead-code removal and scheduling for one function with the given outputs.
pub fn schedule(arena: &Arena, roots: &[Id]) -> Program {
    let n = arena.len();
    let mut live = vec![false; n];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        if live[id as usize] {
            continue;
        }
        live[id as usize] = true;
        match arena.node(id) {
            Node::Add(a, b) | Node::Mul(a, b) => {
                stack.push(a);
                stack.push(b);
            }
            Node::Neg(a) => stack.push(a),
            Node::Sin(k) | Node::Cos(k) => stack.push(arena.var_id(k)),
            _ => {}
        }
    }
    // A negation folds into a subtraction when every live user is an addition
    // and it is not itself an output.
    let mut neg_ok = vec![true; n];
    for &r in roots {
        neg_ok[r as usize] = false;
    }
    for (id, node) in arena.nodes().iter().enumerate() {
        if !live[id] {
            continue;
        }
        match *node {
            Node::Mul(a, b) => {
                neg_ok[a as usize] = false;
                neg_ok[b as usize] = false;
            }
            Node::Neg(a) => neg_ok[a as usize] = false,
            Node::Add(a, b) => {
                // Add(−x, −y) never exists (folded); one side at most becomes a subtraction.
                let _ = (a, b);
            }
            _ => {}
        }
    }
    let mut p = Program {
        roots: roots.to_vec(),
        lets: Vec::new(),
        folded_neg: vec![false; n],
        vars: Vec::new(),
        trig_vars: Vec::new(),
        consts: Vec::new(),
        counts: OpCounts::default(),
    };
    let mut trig = vec![false; arena.var_names.len()];
    for (id, node) in arena.nodes().iter().enumerate() {
        if !live[id] {
            continue;
        }
        match *node {
            Node::Const(_) => p.consts.push(id as Id),
            Node::Var(k) => p.vars.push(k),
            Node::Sin(k) | Node::Cos(k) => trig[k as usize] = true,
            Node::Add(..) => {
                p.lets.push(id as Id);
                p.counts.adds += 1;
            }
            Node::Mul(..) => {
                p.lets.push(id as Id);
                p.counts.muls += 1;
            }
            Node::Neg(_) => {
                if neg_ok[id] {
                    p.folded_neg[id] = true;
                } else {
                    p.lets.push(id as Id);
                    p.counts.negs += 1;
                }
            }
        }
    }
    p.vars.sort_unstable();
    p.trig_vars = (0..trig.len() as u32)
        .filter(|&k| trig[k as usize])
        .collect();
    p.counts.trig = p.trig_vars.len();
    p
}
