//! Stage 6: mirrored subtrees computed in the two lanes of one SIMD register.
//!
//! Aerobat's two wings (and a quadruped's legs, two by two) are sibling subtrees of the same
//! shape: the recursions trace the same operations for both, on the mirrored side's angles,
//! velocities and constants. The emitted code is front-end bound (its time grows with its
//! machine-code bytes, most of them spills of the values live at once), so each pair of
//! mirrored operations is emitted as one two-lane operation (`generated::F2`): half the
//! instructions for that work, and half the registers.
//!
//! Pairing is exact and structural. The coordinates of mirrored subtrees are paired from the
//! model ([`mirrored_variables`]); then, in creation order, a node computed only from one
//! side's values is paired with the other side's node of the same operation whose operands are
//! the partners of its operands (a value shared by both sides pairs with itself, and any
//! constant with any constant). Negations are looked through: a mirror often differs by signs
//! only, which the emitter carries as per-lane signs. Nodes that do not pair stay scalar, and
//! every value computes the same operations as before, lane by lane.

use crate::expr::{Arena, Id, Node};
use crate::model::Model;
use crate::optimize::Program;
use crate::trace::VarKind;
use std::collections::HashMap;

/// A node looked at through its negations: the base node and whether it is negated.
pub fn strip(arena: &Arena, mut x: Id) -> (Id, bool) {
    let mut neg = false;
    while let Node::Neg(y) = arena.node(x) {
        x = y;
        neg = !neg;
    }
    (x, neg)
}

/// Pairs of variable indices `[left, right]` of mirrored sibling subtrees: angles and joint
/// velocities of coordinates in the same position of two children of one body whose subtrees
/// have the same shape (joint kinds, joint counts and children, recursively). Several
/// children of the same shape pair up two by two, in body order.
pub fn mirrored_variables(model: &Model, vars: &[VarKind], floating: bool) -> Vec<[u32; 2]> {
    let nb = model.bodies.len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); nb];
    for (b, body) in model.bodies.iter().enumerate() {
        if let Some(p) = body.parent {
            children[p].push(b);
        }
    }
    // Shape signature and coordinates (pre-order) of each subtree.
    fn shape(model: &Model, children: &[Vec<usize>], b: usize, coords: &mut Vec<usize>) -> String {
        let mut s = String::from("(");
        for j in &model.bodies[b].joints {
            s.push_str(&format!("{:?}", j.kind));
            coords.push(j.coordinate);
        }
        for &c in &children[b] {
            s.push_str(&shape(model, children, c, coords));
        }
        s.push(')');
        s
    }
    let var_of = |kind: VarKind| vars.iter().position(|&v| v == kind).map(|k| k as u32);
    let offset = if floating { 6 } else { 0 };
    let mut out = Vec::new();
    for kids in &children {
        let mut pending: Vec<(String, Vec<usize>)> = Vec::new();
        for &c in kids {
            let mut coords = Vec::new();
            let s = shape(model, &children, c, &mut coords);
            if coords.is_empty() {
                continue;
            }
            match pending.iter().position(|(t, _)| *t == s) {
                Some(i) => {
                    let (_, left) = pending.remove(i);
                    for (&l, &r) in left.iter().zip(&coords) {
                        let kinds = [
                            (VarKind::Theta(l), VarKind::Theta(r)),
                            (VarKind::Vel(l + offset), VarKind::Vel(r + offset)),
                        ];
                        for (kl, kr) in kinds {
                            if let (Some(a), Some(b)) = (var_of(kl), var_of(kr)) {
                                out.push([a, b]);
                            }
                        }
                    }
                }
                None => pending.push((s, coords)),
            }
        }
    }
    out
}

/// The pairs of one function: lane 0 is the left node, lane 1 its mirror.
#[derive(Clone, Debug, Default)]
pub struct Lanes {
    /// `[left, right]` base nodes (never negations), in creation order of the left one; leaves
    /// (variables, sines and cosines) first.
    pub pairs: Vec<[Id; 2]>,
    /// For each node id: its pair and lane, if it is a member of one.
    pub member: HashMap<Id, (usize, usize)>,
    /// For each pair of operations: the right node's operands in the order of the left node's
    /// (the arena orders commutative operands by id, which a mirror need not keep).
    pub operands: HashMap<usize, [[Id; 2]; 2]>,
}

impl Lanes {
    /// True when nothing is paired.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
}

/// Pairs the nodes of `p` computed from one side of a mirrored pair of subtrees with their
/// mirrors (see the module docs). `var_pairs` comes from [`mirrored_variables`].
pub fn pair(arena: &Arena, p: &Program, var_pairs: &[[u32; 2]]) -> Lanes {
    let mut lanes = Lanes::default();
    if var_pairs.is_empty() {
        return lanes;
    }
    let n = arena.len();
    // Live nodes of this function.
    let mut live = vec![false; n];
    for &id in &p.lets {
        live[id as usize] = true;
    }
    // Side of each variable: 1 left, 2 right, 0 shared. A pair is valid by construction (its
    // right node's operands mirror its left node's), so the sides only pick the candidates.
    let nvars = arena.var_names.len();
    let mut var_side = vec![0u8; nvars];
    let mut var_partner = vec![u32::MAX; nvars];
    for &[l, r] in var_pairs {
        var_side[l as usize] = 1;
        var_side[r as usize] = 2;
        var_partner[l as usize] = r;
    }
    let mut side = vec![0u8; n];
    for id in 0..n {
        side[id] = match arena.node(id as Id) {
            Node::Var(k) | Node::Sin(k) | Node::Cos(k) => var_side[k as usize],
            Node::Add(a, b) | Node::Mul(a, b) => side[a as usize] | side[b as usize],
            Node::Neg(a) => side[a as usize],
            Node::Const(_) => 0,
        };
    }
    let left_only = |s: u8| s == 1;
    let right_only = |s: u8| s == 2;
    let mut partner: HashMap<Id, Id> = HashMap::new();
    let add_pair = |lanes: &mut Lanes, partner: &mut HashMap<Id, Id>, l: Id, r: Id| {
        let k = lanes.pairs.len();
        lanes.pairs.push([l, r]);
        lanes.member.insert(l, (k, 0));
        lanes.member.insert(r, (k, 1));
        partner.insert(l, r);
        k
    };
    // Leaves: the paired variables and their sines and cosines, where the function uses both.
    let mut leaf_of: HashMap<(u8, u32), Id> = HashMap::new();
    for id in 0..n as Id {
        match arena.node(id) {
            Node::Var(k) => leaf_of.insert((0, k), id),
            Node::Sin(k) => leaf_of.insert((1, k), id),
            Node::Cos(k) => leaf_of.insert((2, k), id),
            _ => None,
        };
    }
    // A leaf is used when a live node reads it or it is an output.
    let mut read: std::collections::HashSet<Id> = p.roots.iter().copied().collect();
    for &x in &p.lets {
        match arena.node(x) {
            Node::Add(a, b) | Node::Mul(a, b) => read.extend([a, b]),
            Node::Neg(a) => {
                read.insert(a);
            }
            _ => {}
        }
    }
    let used = |id: Id| read.contains(&id);
    let mut leaves: Vec<(Id, Id)> = Vec::new();
    for (&(kind, k), &l) in &leaf_of {
        let r = var_partner[k as usize];
        if r == u32::MAX {
            continue;
        }
        if let Some(&rid) = leaf_of.get(&(kind, r))
            && used(l)
            && used(rid)
        {
            leaves.push((l, rid));
        }
    }
    leaves.sort_unstable();
    for (l, r) in leaves {
        add_pair(&mut lanes, &mut partner, l, r);
    }
    // Index of the right side's live operations by (operation, operand keys).
    const CONST: Id = Id::MAX;
    let key = |x: Id| -> Id {
        let (b, _) = strip(arena, x);
        if arena.as_const(b).is_some() {
            CONST
        } else {
            b
        }
    };
    let mut index: HashMap<(bool, Id, Id), Vec<Id>> = HashMap::new();
    for id in 0..n as Id {
        if !live[id as usize] || !right_only(side[id as usize]) {
            continue;
        }
        if let Node::Add(a, b) | Node::Mul(a, b) = arena.node(id) {
            let is_mul = matches!(arena.node(id), Node::Mul(..));
            let (x, y) = (key(a), key(b));
            index
                .entry((is_mul, x.min(y), x.max(y)))
                .or_default()
                .push(id);
        }
    }
    let mut taken = vec![false; n];
    for id in 0..n as Id {
        if !live[id as usize] || !left_only(side[id as usize]) {
            continue;
        }
        let (is_mul, a, b) = match arena.node(id) {
            Node::Add(a, b) => (false, a, b),
            Node::Mul(a, b) => (true, a, b),
            _ => continue,
        };
        // The key each operand's mirror must have.
        let mirror = |x: Id| -> Option<Id> {
            let (base, _) = strip(arena, x);
            if arena.as_const(base).is_some() {
                Some(CONST)
            } else if side[base as usize] == 0 {
                Some(base)
            } else {
                partner.get(&base).copied()
            }
        };
        let (Some(ma), Some(mb)) = (mirror(a), mirror(b)) else {
            continue;
        };
        let Some(cands) = index.get(&(is_mul, ma.min(mb), ma.max(mb))) else {
            continue;
        };
        // Of several candidates, a mirror's constants have the same magnitudes.
        let consts_of = |x: Id| -> Vec<f64> {
            match arena.node(x) {
                Node::Add(a, b) | Node::Mul(a, b) => [a, b]
                    .iter()
                    .filter_map(|&o| arena.as_const(strip(arena, o).0).map(f64::abs))
                    .collect(),
                _ => Vec::new(),
            }
        };
        let mine = consts_of(id);
        let free = || cands.iter().copied().filter(|&r| !taken[r as usize]);
        let Some(r) = free()
            .find(|&r| consts_of(r) == mine)
            .or_else(|| free().next())
        else {
            continue;
        };
        let (Node::Add(ra, rb) | Node::Mul(ra, rb)) = arena.node(r) else {
            continue;
        };
        // Align the right operands with the left ones.
        let (ra, rb) = if key(ra) == ma && key(rb) == mb {
            (ra, rb)
        } else {
            (rb, ra)
        };
        taken[r as usize] = true;
        let k = add_pair(&mut lanes, &mut partner, id, r);
        lanes.operands.insert(k, [[a, ra], [b, rb]]);
    }
    lanes
}
