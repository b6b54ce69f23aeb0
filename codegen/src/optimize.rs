//! Stage 5: per-function optimization and scheduling.
//!
//! Hash-consing in [`crate::expr`] already merges every repeated subexpression
//! across all outputs of a function (they live in one arena). This stage first
//! rewrites each function's DAG algebraically ([`optimize`]: common factors
//! pulled out of sums, a·b + a·c → a·(b + c), without recomputing any shared
//! node; the result is checked against the traced outputs at random points),
//! then removes dead code ([`schedule`]): it keeps only the nodes reachable from
//! the outputs, in topological order, decides which negations fold into
//! subtractions, and counts the operations that will be emitted.

use crate::expr::{Arena, Id, Node};
use serde::Serialize;
use std::collections::HashMap;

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

/// Mirror-blind keys of nodes, which break the rewrite's ties (see [`rewrite`]).
///
/// Mirrored subtrees ([`crate::lanes`]) are traced with the same operations on partner
/// variables, but the arena numbers the two sides' nodes in different relative orders. Ties
/// broken by id then factor a sum on one side differently from its mirror, which cannot be
/// paired into one two-lane operation. A node's key is a hash of its structure in which a
/// variable stands for its pair, a constant for its magnitude and a negation for its operand,
/// so a node and its mirror have the same key, and ties break the same way on both sides.
/// Without mirrored variables the key is the id (the plain order).
#[derive(Clone, Debug)]
pub struct MirrorKeys {
    /// Per variable: the smaller index of its pair (itself when unpaired); empty for none.
    canon: Vec<u32>,
    /// Per variable: 1 left, 2 right, 0 unpaired.
    var_side: Vec<u8>,
    /// Per node: its mirror-blind hash.
    keys: Vec<u64>,
    /// Per node: the largest paired index of its variables (+1; 0 for none), which keeps a
    /// sorted sum in about the tracer's order (body by body).
    last_var: Vec<u32>,
    /// Per node: the sides its variables come from (bit 1 left, bit 2 right).
    sides: Vec<u8>,
}

impl MirrorKeys {
    /// Keys for `nvars` variables with the pairs `[left, right]` of
    /// [`crate::lanes::mirrored_variables`].
    pub fn new(nvars: usize, pairs: &[[u32; 2]]) -> Self {
        let mut canon: Vec<u32> = Vec::new();
        let mut var_side = Vec::new();
        if !pairs.is_empty() {
            canon = (0..nvars as u32).collect();
            var_side = vec![0; nvars];
            for &[l, r] in pairs {
                let m = l.min(r);
                for (k, side) in [(l, 1), (r, 2)] {
                    if let (Some(c), Some(s)) =
                        (canon.get_mut(k as usize), var_side.get_mut(k as usize))
                    {
                        *c = m;
                        *s = side;
                    }
                }
            }
        }
        MirrorKeys {
            canon,
            var_side,
            keys: Vec::new(),
            last_var: Vec::new(),
            sides: Vec::new(),
        }
    }

    /// Keys every node of `arena` not yet keyed (children come before their users).
    fn extend(&mut self, arena: &Arena) {
        if self.canon.is_empty() {
            return;
        }
        let mix = |tag: u64, a: u64, b: u64| -> u64 {
            // splitmix64's finalizer over the packed fields.
            let mut z = tag
                .wrapping_mul(0x9e37_79b9_7f4a_7c15)
                .wrapping_add(a.rotate_left(17))
                ^ b.wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        while self.keys.len() < arena.len() {
            let id = self.keys.len() as Id;
            let var = |k: u32| u64::from(self.canon.get(k as usize).copied().unwrap_or(k));
            let side = match arena.node(id) {
                Node::Var(k) | Node::Sin(k) | Node::Cos(k) => {
                    self.var_side.get(k as usize).copied().unwrap_or(0)
                }
                Node::Neg(a) => self.sides[a as usize],
                Node::Add(a, b) | Node::Mul(a, b) => {
                    self.sides[a as usize] | self.sides[b as usize]
                }
                Node::Const(_) => 0,
            };
            self.sides.push(side);
            let last = match arena.node(id) {
                Node::Var(k) | Node::Sin(k) | Node::Cos(k) => var(k) as u32 + 1,
                Node::Neg(a) => self.last_var[a as usize],
                Node::Add(a, b) | Node::Mul(a, b) => {
                    self.last_var[a as usize].max(self.last_var[b as usize])
                }
                Node::Const(_) => 0,
            };
            self.last_var.push(last);
            let key = match arena.node(id) {
                Node::Const(_) => mix(1, arena.as_const(id).unwrap_or(0.0).abs().to_bits(), 0),
                Node::Var(k) => mix(2, var(k), 0),
                Node::Sin(k) => mix(3, var(k), 0),
                Node::Cos(k) => mix(4, var(k), 0),
                Node::Neg(a) => self.keys[a as usize],
                Node::Add(a, b) | Node::Mul(a, b) => {
                    let (x, y) = (self.keys[a as usize], self.keys[b as usize]);
                    let tag = if matches!(arena.node(id), Node::Add(..)) {
                        5
                    } else {
                        6
                    };
                    mix(tag, x.min(y), x.max(y))
                }
            };
            self.keys.push(key);
        }
    }

    /// The sort key of `id`: (last paired variable, mirror-blind key, id). Call
    /// [`Self::extend`] first.
    fn of(&self, id: Id) -> (u32, u64, Id) {
        let i = id as usize;
        match (self.last_var.get(i), self.keys.get(i)) {
            (Some(&l), Some(&k)) => (l, k, id),
            _ => (0, u64::from(id), id),
        }
    }

    /// True when every one of `ids` is computed from one side's variables (and unpaired
    /// ones): a sum that has a mirror. Sums over both sides keep their order.
    fn one_sided(&self, ids: impl IntoIterator<Item = Id>) -> bool {
        let all = ids.into_iter().fold(0u8, |m, id| {
            m | self.sides.get(id as usize).copied().unwrap_or(3)
        });
        all == 1 || all == 2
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

/// The nodes reachable from `roots`, and each one's number of uses (by live nodes and as a
/// root). `through_trig` also marks the variable under each `sin`/`cos` live, as the
/// scheduler must load it; the rewrite treats trigonometric nodes as leaves.
fn liveness(arena: &Arena, roots: &[Id], through_trig: bool) -> (Vec<bool>, Vec<u32>) {
    let n = arena.len();
    let mut uses = vec![0u32; n];
    let mut live = vec![false; n];
    let mut stack: Vec<Id> = roots.to_vec();
    for &r in roots {
        uses[r as usize] += 1;
    }
    while let Some(id) = stack.pop() {
        if live[id as usize] {
            continue;
        }
        live[id as usize] = true;
        match arena.node(id) {
            Node::Add(a, b) | Node::Mul(a, b) => {
                uses[a as usize] += 1;
                uses[b as usize] += 1;
                stack.push(a);
                stack.push(b);
            }
            Node::Neg(a) => {
                uses[a as usize] += 1;
                stack.push(a);
            }
            Node::Sin(k) | Node::Cos(k) if through_trig => stack.push(arena.var_id(k)),
            _ => {}
        }
    }
    (live, uses)
}

/// Dead-code removal and scheduling for one function with the given outputs.
pub fn schedule(arena: &Arena, roots: &[Id]) -> Program {
    let n = arena.len();
    let (live, _) = liveness(arena, roots, true);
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
    let creation: Vec<usize> = p.roots.iter().map(|&r| r as usize).collect();
    p.lets = demand_order(arena, &p, &creation, &[]);
    p
}

/// Re-orders a scheduled function's lets for its output layout: the roots are visited column
/// by column of the recursion, from the last column (the leaves) to the first, M, C and the
/// vectors of one column together. Each column's values (its column forces, its bodies'
/// composite terms) are then used right after they are computed instead of waiting for the
/// other matrices, which halves the values live at once in Aerobat's fused M + C + G (mean
/// 121 → 55) and the spills that come with them. `outputs` holds one flag per output, true
/// for an nv × nv matrix (roots row-major), false for a vector of nv; `pairs` are the
/// function's two-lane pairs ([`crate::lanes::Lanes::pairs`]), emitted member by member.
pub fn order_by_columns(
    arena: &Arena,
    p: &mut Program,
    outputs: &[bool],
    nv: usize,
    pairs: &[[Id; 2]],
) {
    let keys = column_keys(outputs, nv);
    if keys.len() != p.roots.len() {
        return;
    }
    let lets = demand_order(arena, p, &keys, pairs);
    // Vector functions traced by RNEA can prefer the tracer's order: keep the tighter one.
    if live_span(arena, p, &lets) < live_span(arena, p, &p.lets) {
        p.lets = lets;
    }
}

/// The visiting key of every root of [`order_by_columns`]: entry (i, j) of a matrix at
/// nv − max(i, j), entry k of a vector at nv − k (column by column from the last).
fn column_keys(outputs: &[bool], nv: usize) -> Vec<usize> {
    let mut keys = Vec::new();
    for &matrix in outputs {
        if matrix {
            keys.extend((0..nv * nv).map(|k| nv - (k / nv).max(k % nv)));
        } else {
            keys.extend((0..nv).map(|k| nv - k));
        }
    }
    keys
}

/// Σ over the lets of the distance from definition to last use, in `lets` order: the number
/// of values live at once, summed over the function (roots are stored where computed).
fn live_span(arena: &Arena, p: &Program, lets: &[Id]) -> usize {
    let mut pos = vec![usize::MAX; arena.len()];
    let mut last = vec![0usize; lets.len()];
    for (i, &id) in lets.iter().enumerate() {
        pos[id as usize] = i;
        let through = |x: Id| match arena.node(x) {
            Node::Neg(y) if p.folded_neg[x as usize] => y,
            _ => x,
        };
        let ops = match arena.node(id) {
            Node::Add(a, b) | Node::Mul(a, b) => [Some(through(a)), Some(through(b))],
            Node::Neg(a) => [Some(a), None],
            _ => [None, None],
        };
        for o in ops.into_iter().flatten() {
            if let Some(&d) = pos.get(o as usize).filter(|&&d| d != usize::MAX) {
                last[d] = i;
            }
        }
    }
    last.iter()
        .enumerate()
        .map(|(d, &l)| l.saturating_sub(d))
        .sum()
}

/// The lets in demand order: for each root in turn (ascending `key`, one per root, then root
/// order), the not yet emitted nodes it needs, each operand before its user (a depth-first
/// post-order). A value is then computed just before its first use instead of where the tracer
/// happened to create it, which shortens live ranges (fewer registers spilled) without changing
/// any operation. Two refinements, each measured side by side (`generated/bench/compare.sh`):
/// - a member of one of `pairs` (two-lane pairs, [`crate::lanes`]) is followed by its partner,
///   which the emitter computes in the same vector operation anyway, so their users come
///   together too (the quadruped's chunked C and fused M+C+G 1.08–1.12× faster: values cross
///   the chunk boundaries less);
/// - a root's chain (the lets only it uses) is emitted as soon as the lets it shares with
///   others are, where it ends their live ranges, instead of at its root's turn (Aerobat's
///   fused M+C+G 1.02×, 0.3 KB shorter).
fn demand_order(arena: &Arena, p: &Program, key: &[usize], pairs: &[[Id; 2]]) -> Vec<Id> {
    let n = arena.len();
    let mut is_let = vec![false; n];
    for &id in &p.lets {
        is_let[id as usize] = true;
    }
    let through = |x: Id| match arena.node(x) {
        Node::Neg(y) if p.folded_neg[x as usize] => y,
        _ => x,
    };
    let operands = |x: Id| -> [Option<Id>; 2] {
        match arena.node(x) {
            Node::Add(a, b) | Node::Mul(a, b) => [Some(through(a)), Some(through(b))],
            Node::Neg(a) => [Some(a), None],
            _ => [None, None],
        }
    };
    let mut done = vec![false; n];
    let mut out = Vec::with_capacity(p.lets.len());
    let mut partner: HashMap<Id, Id> = HashMap::new();
    for &[l, r] in pairs {
        partner.insert(l, r);
        partner.insert(r, l);
    }
    let mut order: Vec<usize> = (0..p.roots.len()).collect();
    order.sort_by_key(|&k| (key[k], k));
    let roots: Vec<Id> = order.iter().map(|&k| through(p.roots[k])).collect();
    let EagerRoots {
        roots: chains,
        mut pending,
        waiting,
    } = EagerRoots::new(&is_let, &roots, p.lets.iter().copied(), operands);
    for &r in &roots {
        if !is_let[r as usize] || done[r as usize] {
            continue;
        }
        // `r` with every let it still needs, then the chains this made ready.
        let mut ready: Vec<usize> = Vec::new();
        let mut stack = vec![(r, false)];
        while let Some((x, expanded)) = stack
            .pop()
            .or_else(|| ready.pop().map(|k| (chains[k], false)))
        {
            if done[x as usize] {
                continue;
            }
            if expanded {
                done[x as usize] = true;
                out.push(x);
                // The partner next (its operands are the partners of x's: done, or next).
                if let Some(&y) = partner.get(&x)
                    && is_let[y as usize]
                    && !done[y as usize]
                {
                    stack.push((y, false));
                }
                for &k in waiting.get(&x).map(Vec::as_slice).unwrap_or(&[]) {
                    pending[k] -= 1;
                    if pending[k] == 0 {
                        ready.push(k);
                    }
                }
                continue;
            }
            stack.push((x, true));
            for o in operands(x).into_iter().flatten().rev() {
                if is_let[o as usize] && !done[o as usize] {
                    stack.push((o, false));
                }
            }
        }
    }
    debug_assert_eq!(out.len(), p.lets.len());
    out
}

/// The roots' chains for [`demand_order`]: each root with the lets only it uses, and the
/// lets its chain shares with others, which must be emitted first.
struct EagerRoots {
    /// Distinct roots that are lets, in visiting order.
    roots: Vec<Id>,
    /// Per root: its shared inputs not yet emitted (initially all of them).
    pending: Vec<usize>,
    /// Per shared let: the roots whose chains read it.
    waiting: HashMap<Id, Vec<usize>>,
}

impl EagerRoots {
    fn new(
        is_let: &[bool],
        roots: &[Id],
        lets: impl Iterator<Item = Id>,
        operands: impl Fn(Id) -> [Option<Id>; 2],
    ) -> Self {
        let n = is_let.len();
        // Uses of each let by lets and as a root.
        let mut uses = vec![0u32; n];
        for x in lets {
            for o in operands(x).into_iter().flatten() {
                uses[o as usize] += 1;
            }
        }
        for &r in roots {
            uses[r as usize] += 1;
        }
        let mut seen = vec![false; n];
        let mut chain_roots = Vec::new();
        let mut pending = Vec::new();
        let mut waiting: HashMap<Id, Vec<usize>> = HashMap::new();
        for &r in roots {
            if !is_let[r as usize] || std::mem::replace(&mut seen[r as usize], true) {
                continue;
            }
            let k = chain_roots.len();
            chain_roots.push(r);
            // The chain: r, then its operands used once (by the chain), recursively.
            let mut inputs = Vec::new();
            let mut stack = vec![r];
            while let Some(x) = stack.pop() {
                for o in operands(x).into_iter().flatten() {
                    if !is_let[o as usize] {
                        continue;
                    }
                    if uses[o as usize] == 1 && !seen[o as usize] {
                        seen[o as usize] = true;
                        stack.push(o);
                    } else {
                        inputs.push(o);
                    }
                }
            }
            inputs.sort_unstable();
            inputs.dedup();
            pending.push(inputs.len());
            for i in inputs {
                waiting.entry(i).or_default().push(k);
            }
        }
        EagerRoots {
            roots: chain_roots,
            pending,
            waiting,
        }
    }
}

/// One product term of a flattened sum: sign and factors (node ids, ascending).
#[derive(Clone, Debug)]
struct Term {
    neg: bool,
    factors: Vec<Id>,
}

/// Algebraic rewriting of one function's DAG before scheduling: returns new output ids
/// (new nodes are appended to `arena`; the old ones stay, dead code is dropped later).
///
/// Maximal trees of additions (and of multiplications) whose interior nodes are used
/// once in this function are flattened into sums of products; in each sum the factor
/// shared by the most terms is pulled out, recursively (a·b + a·c → a·(b + c)). A node
/// used more than once stays an atom, so nothing that is shared is ever recomputed and
/// the count of operations can only go down. Only exact algebraic identities are
/// used (distributivity, associativity, commutativity): the result differs from the
/// traced expression by floating-point rounding only.
pub fn rewrite(
    arena: &mut Arena,
    roots: &[Id],
    split: u8,
    reuse: bool,
    mirror: &mut MirrorKeys,
) -> Vec<Id> {
    let n = arena.len();
    let (live, uses) = liveness(arena, roots, false);
    // absorbed[c]: c is used once, by a parent that flattens it (sum into sum, product
    // into sum or product); such nodes are never materialized on their own.
    let mut absorbed = vec![false; n];
    for id in 0..n {
        if !live[id] {
            continue;
        }
        let single = |c: Id| uses[c as usize] == 1;
        match arena.node(id as Id) {
            Node::Add(a, b) => {
                for c in [a, b] {
                    if single(c)
                        && matches!(arena.node(c), Node::Add(..) | Node::Mul(..) | Node::Neg(_))
                    {
                        absorbed[c as usize] = true;
                    }
                }
            }
            Node::Neg(a) if single(a) && matches!(arena.node(a), Node::Add(..) | Node::Mul(..)) => {
                absorbed[a as usize] = true;
            }
            Node::Mul(a, b) => {
                for c in [a, b] {
                    if single(c) && matches!(arena.node(c), Node::Mul(..)) {
                        absorbed[c as usize] = true;
                    }
                }
            }
            _ => {}
        }
    }
    let mut new_id: Vec<Id> = (0..n as Id).collect();
    let avail = Avail { live: &live, reuse };
    for id in 0..n {
        if !live[id] || absorbed[id] {
            continue;
        }
        let node = arena.node(id as Id);
        if !matches!(node, Node::Add(..) | Node::Mul(..) | Node::Neg(_)) {
            continue;
        }
        let mut terms = Vec::new();
        expand_sum(
            arena, &absorbed, &new_id, split, id as Id, false, &mut terms,
        );
        mirror.extend(arena);
        let sided = mirror.one_sided(terms.iter().flat_map(|t| t.factors.iter().copied()));
        for t in &mut terms {
            if sided {
                t.factors.sort_unstable_by_key(|&f| mirror.of(f));
            } else {
                t.factors.sort_unstable();
            }
        }
        new_id[id] = build_sum(arena, &avail, mirror, terms);
    }
    roots.iter().map(|&r| new_id[r as usize]).collect()
}

/// Maps an atom to its rebuilt id, moving a negation or a negative constant into the sign.
fn atom(arena: &mut Arena, new_id: &[Id], x: Id, neg: &mut bool) -> Id {
    let y = new_id[x as usize];
    match arena.node(y) {
        Node::Neg(z) => {
            *neg = !*neg;
            z
        }
        Node::Const(_) => {
            let c = arena.as_const(y).unwrap_or(0.0);
            if c < 0.0 {
                *neg = !*neg;
                arena.constant(-c)
            } else {
                y
            }
        }
        _ => y,
    }
}

fn expand_sum(
    arena: &mut Arena,
    absorbed: &[bool],
    new_id: &[Id],
    split: u8,
    id: Id,
    neg: bool,
    out: &mut Vec<Term>,
) {
    // Explicit stack: sums accumulated over many bodies are long chains.
    let mut stack = vec![(id, neg)];
    while let Some((x, neg)) = stack.pop() {
        match arena.node(x) {
            Node::Add(a, b) => {
                for c in [b, a] {
                    if absorbed[c as usize] {
                        stack.push((c, neg));
                    } else {
                        let mut t = Term {
                            neg,
                            factors: Vec::new(),
                        };
                        let f = atom(arena, new_id, c, &mut t.neg);
                        push_factor(arena, split, f, &mut t);
                        out.push(t);
                    }
                }
            }
            Node::Neg(a) => {
                if absorbed[a as usize] {
                    stack.push((a, !neg));
                } else {
                    let mut s = !neg;
                    let f = atom(arena, new_id, a, &mut s);
                    out.push(Term {
                        neg: s,
                        factors: vec![f],
                    });
                }
            }
            Node::Mul(..) => {
                let mut t = Term {
                    neg,
                    factors: Vec::new(),
                };
                let mut ps = vec![x];
                while let Some(p) = ps.pop() {
                    match arena.node(p) {
                        Node::Mul(a, b) if p == x || absorbed[p as usize] => {
                            ps.push(b);
                            ps.push(a);
                        }
                        _ => {
                            let f = atom(arena, new_id, p, &mut t.neg);
                            push_factor(arena, split, f, &mut t);
                        }
                    }
                }
                out.push(t);
            }
            _ => {
                let mut s = neg;
                let f = atom(arena, new_id, x, &mut s);
                out.push(Term {
                    neg: s,
                    factors: vec![f],
                });
            }
        }
    }
}

/// Adds a factor to a term. With `split` 1 a numeric multiple `c·x` (even a shared one)
/// contributes c and x separately, so that the coefficient can be factored out of the
/// sum; with `split` 2 every product does (the shared node may stay live elsewhere, so
/// [`optimize`] keeps a split variant only when it counts fewer operations).
fn push_factor(arena: &mut Arena, split: u8, f: Id, t: &mut Term) {
    if let Node::Mul(c, x) = arena.node(f)
        && (split > 1 || (split == 1 && arena.as_const(c).is_some()))
    {
        // A numeric factor is always the first child (see `Arena::mul`).
        let mut neg = t.neg;
        let c = atom_const(arena, c, &mut neg);
        t.neg = neg;
        t.factors.push(c);
        t.factors.push(x);
        return;
    }
    t.factors.push(f);
}

fn atom_const(arena: &mut Arena, c: Id, neg: &mut bool) -> Id {
    let v = arena.as_const(c).unwrap_or(0.0);
    if v < 0.0 {
        *neg = !*neg;
        arena.constant(-v)
    } else {
        c
    }
}

/// Product of sorted factors (left fold).
fn build_product(arena: &mut Arena, av: &Avail<'_>, factors: &[Id]) -> Id {
    let mut fs = factors.to_vec();
    // Reuse products of two factors that the function computes anyway.
    if av.reuse && fs.len() >= 3 && fs.len() <= PAIR_SEARCH {
        'search: loop {
            for i in 0..fs.len() {
                for j in i + 1..fs.len() {
                    let (x, y) = ordered(fs[i], fs[j]);
                    if let Some(p) = av.has(arena.find(Node::Mul(x, y))) {
                        fs[i] = p;
                        fs.remove(j);
                        continue 'search;
                    }
                }
            }
            break;
        }
    }
    let mut acc = ONE_ID;
    for &f in &fs {
        acc = arena.mul(acc, f);
    }
    acc
}

const ONE_ID: Id = crate::expr::ONE;

/// Greedy factoring of a sum of products: pull out the factor shared by most terms.
fn build_sum(arena: &mut Arena, av: &Avail<'_>, mirror: &mut MirrorKeys, terms: Vec<Term>) -> Id {
    if terms.len() > 1 {
        let mut count: HashMap<Id, usize> = HashMap::new();
        for t in &terms {
            let mut prev = None;
            for &f in &t.factors {
                if prev != Some(f) {
                    *count.entry(f).or_insert(0) += 1;
                }
                prev = Some(f);
            }
        }
        // Most shared factor; ties broken by the smallest key in a sum that has a mirror (the
        // same choice on both sides), else by the smallest id (deterministic output).
        let sided = mirror.one_sided(terms.iter().flat_map(|t| t.factors.iter().copied()));
        let key = |f: Id| if sided { mirror.of(f) } else { (0, 0, f) };
        let best = count
            .iter()
            .filter(|&(_, &c)| c >= 2)
            .max_by(|a, b| a.1.cmp(b.1).then(key(*b.0).cmp(&key(*a.0))))
            .map(|(&f, _)| f);
        if let Some(x) = best {
            let (mut with, without): (Vec<Term>, Vec<Term>) =
                terms.into_iter().partition(|t| t.factors.contains(&x));
            for t in &mut with {
                if let Some(k) = t.factors.iter().position(|&f| f == x) {
                    t.factors.remove(k);
                }
            }
            let inner = build_sum(arena, av, mirror, with);
            let factored = arena.mul(x, inner);
            if without.is_empty() {
                return factored;
            }
            let rest = build_sum(arena, av, mirror, without);
            return arena.add(factored, rest);
        }
    }
    let mut items: Vec<(Id, bool)> = terms
        .iter()
        .map(|t| (build_product(arena, av, &t.factors), t.neg))
        .collect();
    mirror.extend(arena);
    if mirror.one_sided(items.iter().map(|&(p, _)| p)) {
        // A mirror's terms come in another order when the two sides' sums were flattened
        // from differently grouped trees: summing in key order gives both the same chain.
        items.sort_by_key(|&(p, _)| mirror.of(p));
        // `c − x` and its mirror `x + c'` (c' = −c) are one value up to sign: summed with the
        // first non-numeric term positive, both become `x + c'`, one node, which pairs.
        if items
            .iter()
            .find(|&&(p, _)| arena.as_const(p).is_none())
            .is_some_and(|&(_, neg)| neg)
        {
            for it in &mut items {
                it.1 = !it.1;
            }
            let s = chain(arena, av, items);
            return arena.neg(s);
        }
    }
    chain(arena, av, items)
}

/// The signed sum of `items` in their order, reusing sums of two terms that the function
/// computes anyway (x + y built elsewhere).
fn chain(arena: &mut Arena, av: &Avail<'_>, mut items: Vec<(Id, bool)>) -> Id {
    if av.reuse && items.len() >= 3 && items.len() <= PAIR_SEARCH {
        while let Some((i, j, s)) = find_pair(arena, av, &items) {
            let neg = items[i].1 && items[j].1;
            items[i] = (s, neg);
            items.remove(j);
        }
    }
    let mut acc = crate::expr::ZERO;
    for &(p, neg) in &items {
        acc = if neg {
            arena.sub(acc, p)
        } else {
            arena.add(acc, p)
        };
    }
    acc
}

/// Longest sum or product searched for reusable pairs (the search is cubic in it).
const PAIR_SEARCH: usize = 24;

/// Nodes known to be computed by the function being rewritten: live before the pass,
/// or created by it.
struct Avail<'a> {
    live: &'a [bool],
    /// Search for reusable pairs at all (costly: done in one final pass only).
    reuse: bool,
}

impl Avail<'_> {
    fn has(&self, id: Option<Id>) -> Option<Id> {
        id.filter(|&x| self.live.get(x as usize).is_none_or(|&l| l))
    }
}

fn ordered(a: Id, b: Id) -> (Id, Id) {
    if a <= b { (a, b) } else { (b, a) }
}

/// Two signed terms whose sum (or difference) is an available node: (i, j, node), i < j.
fn find_pair(arena: &Arena, av: &Avail<'_>, items: &[(Id, bool)]) -> Option<(usize, usize, Id)> {
    for i in 0..items.len() {
        for j in i + 1..items.len() {
            let ((a, na), (b, nb)) = (items[i], items[j]);
            let found = if na == nb {
                let (x, y) = ordered(a, b);
                av.has(arena.find(Node::Add(x, y)))
            } else {
                // x − y = Add(x, Neg(y)).
                let (x, y) = if na { (b, a) } else { (a, b) };
                av.has(arena.find(Node::Neg(y))).and_then(|ny| {
                    let (p, q) = ordered(x, ny);
                    av.has(arena.find(Node::Add(p, q)))
                })
            };
            if let Some(s) = found {
                return Some((i, j, s));
            }
        }
    }
    None
}

/// Evaluates the traced outputs `old` and their rewritten forms `new` at `states` seeded
/// random points (every variable uniform in [−1, 1]: the rewrites are identities for all
/// values, not only for rotations) and fails when they differ by more than
/// [`crate::check::TOLERANCE`] relative to the largest output.
pub fn verify(
    arena: &Arena,
    old: &[Id],
    new: &[Id],
    states: usize,
    seed: u64,
) -> Result<f64, String> {
    let mut rng = crate::check::Rng::new(seed);
    let mut worst = 0.0f64;
    // Nodes the traced outputs are computed from: rounding differences between two orders of
    // evaluation scale with these magnitudes (at most about 10⁴ ε of the largest for the sums
    // the generator builds), so that bound is also accepted as an absolute difference. Outputs
    // that are zero up to rounding (the G of a joint about the vertical) would otherwise
    // compare noise with noise.
    let mut cone = vec![false; arena.len()];
    let mut stack: Vec<Id> = old.to_vec();
    while let Some(id) = stack.pop() {
        if std::mem::replace(&mut cone[id as usize], true) {
            continue;
        }
        match arena.node(id) {
            Node::Add(a, b) | Node::Mul(a, b) => stack.extend([a, b]),
            Node::Neg(a) => stack.push(a),
            _ => {}
        }
    }
    for s in 0..states {
        let vars: Vec<f64> = (0..arena.var_names.len())
            .map(|_| rng.uniform(-1.0, 1.0))
            .collect();
        let val = arena.eval(&vars);
        let floor = val
            .iter()
            .zip(&cone)
            .filter(|(_, c)| **c)
            .fold(0.0f64, |m, (x, _)| m.max(x.abs()))
            * (ROUNDING_TERMS * f64::EPSILON / crate::check::TOLERANCE);
        let scale = old
            .iter()
            .map(|&i| val[i as usize].abs())
            .fold(floor.max(1e-300), f64::max);
        for (k, (&a, &b)) in old.iter().zip(new).enumerate() {
            let r = (val[a as usize] - val[b as usize]).abs() / scale;
            if !(r <= crate::check::TOLERANCE) {
                return Err(format!(
                    "codegen internal error: rewritten output {k} differs from the traced one by {r:.3e} (relative) at random state {s}"
                ));
            }
            worst = worst.max(r);
        }
    }
    Ok(worst)
}

/// Rewrites one function's outputs (see [`rewrite`]), checks the result against the
/// traced outputs (see [`verify`]) and schedules it. Two variants are tried — shared
/// products kept as atoms, every shared product split into its two factors — each
/// repeated while it helps; the variant with
/// the fewest operations is kept (the plain schedule of the traced outputs included).
pub fn optimize(arena: &mut Arena, roots: &[Id], seed: u64) -> Result<Program, String> {
    let mirror = MirrorKeys::new(arena.var_names.len(), &[]);
    optimize_with(arena, roots, seed, &[0, 2], &mirror)
}

/// Added to a `split` value of [`rewrite`] in [`optimize_with`]'s variants: every pass, not
/// only the last, reuses pairs the function already computes (Aerobat's fused
/// `mass_coriolis_gravity`: 2,238 → 2,236 operations).
pub const REUSE_EVERY_PASS: u8 = 4;

/// [`optimize`] with a chosen list of factoring variants (`split` values of [`rewrite`],
/// optionally plus [`REUSE_EVERY_PASS`]).
pub fn optimize_with(
    arena: &mut Arena,
    roots: &[Id],
    seed: u64,
    variants: &[u8],
    mirror: &MirrorKeys,
) -> Result<Program, String> {
    let mut best = schedule(arena, roots);
    let mut best_roots = roots.to_vec();
    let mut best_arena: Option<Arena> = None;
    // Variant 1 (split numeric multiples only) never beat both others on the shipped models.
    // Each variant rewrites its own copy of the arena: the nodes another variant created would
    // shift the ids that break the factoring's ties.
    for &split in variants {
        let mut a = arena.clone();
        let mut keys = mirror.clone();
        let mut cur = roots.to_vec();
        let mut cur_ops = usize::MAX;
        let mut found: Option<(Program, Vec<Id>)> = None;
        let (split, every) = (split % REUSE_EVERY_PASS, split >= REUSE_EVERY_PASS);
        for _ in 0..MAX_PASSES {
            let next = rewrite(&mut a, &cur, split, every, &mut keys);
            let p = schedule(&a, &next);
            if p.counts.total() >= cur_ops {
                break;
            }
            cur_ops = p.counts.total();
            cur = next;
            found = Some((p, cur.clone()));
        }
        let Some((mut p, mut r)) = found else {
            continue;
        };
        // One last pass that also reuses pairs the function already computes.
        let next = rewrite(&mut a, &r, split, true, &mut keys);
        let q = schedule(&a, &next);
        if q.counts.total() < p.counts.total() {
            p = q;
            r = next;
        }
        if p.counts.total() < best.counts.total() {
            best = p;
            best_roots = r;
            best_arena = Some(a);
        }
    }
    if let Some(a) = best_arena {
        *arena = a;
    }
    verify(arena, roots, &best_roots, 2, seed)?;
    Ok(best)
}

/// Terms whose rounding errors [`verify`] allows to accumulate (see there).
const ROUNDING_TERMS: f64 = 1e4;

/// Rewrite passes per variant (each pass exposes new single-use sums to the next).
const MAX_PASSES: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_common_terms_and_keeps_shared_nodes() {
        let mut a = Arena::new();
        let x = a.new_var("x");
        let y = a.new_var("y");
        let z = a.new_var("z");
        let w = a.new_var("w");
        // x·y + x·z + x·w: three muls and two adds become one mul and two adds.
        let xy = a.mul(x, y);
        let xz = a.mul(x, z);
        let xw = a.mul(x, w);
        let s = a.sum([xy, xz, xw]);
        let before = schedule(&a, &[s]).counts.total();
        let p = optimize(&mut a, &[s], 7).expect("verified");
        assert_eq!(before, 5);
        assert_eq!(p.counts.total(), 3);
        // With x·y also an output it stays an atom: nothing is recomputed.
        let p2 = optimize(&mut a, &[s, xy], 7).expect("verified");
        assert!(p2.counts.total() <= schedule(&a, &[s, xy]).counts.total());
        assert!(p2.roots.contains(&xy));
    }

    #[test]
    fn column_order_keeps_every_let_and_tightens_live_ranges() {
        // A 2 × 2 "matrix" and a vector of 2 whose column-1 entries share a value that the
        // tracer created first: visiting column 1 first computes it next to its users.
        let mut a = Arena::new();
        let v: Vec<Id> = (0..6).map(|k| a.new_var(&format!("x{k}"))).collect();
        let shared = a.mul(v[0], v[1]);
        let c0 = a.mul(v[2], v[3]);
        let m00 = a.add(c0, v[4]);
        let m01 = a.add(shared, v[5]);
        let e = a.mul(shared, v[2]);
        let m11 = a.add(e, v[3]);
        let g1 = a.add(shared, v[4]);
        let g0 = a.mul(c0, v[5]);
        let roots = [m00, m01, m01, m11, g0, g1];
        let mut p = schedule(&a, &roots);
        let before = p.lets.clone();
        order_by_columns(&a, &mut p, &[true, false], 2, &[]);
        let mut sorted = p.lets.clone();
        sorted.sort_unstable();
        let mut expected = before.clone();
        expected.sort_unstable();
        assert_eq!(sorted, expected, "a permutation of the same lets");
        let pos = |x: Id| p.lets.iter().position(|&y| y == x);
        for &id in &p.lets {
            if let Node::Add(x, y) | Node::Mul(x, y) = a.node(id) {
                for o in [x, y] {
                    if let Some(po) = pos(o) {
                        assert!(po < pos(id).expect("scheduled"), "operand before its user");
                    }
                }
            }
        }
        assert!(live_span(&a, &p, &p.lets) <= live_span(&a, &p, &before));
        // The column order visits column 1 first, starting with its shared value (the eager
        // chains make the tracer's order as tight here, so `order_by_columns` may keep that).
        let keys = column_keys(&[true, false], 2);
        assert_eq!(demand_order(&a, &p, &keys, &[])[0], shared);
    }

    #[test]
    fn mirror_keys_give_a_sum_and_its_mirror_one_shape() {
        // A left sum and its mirror whose factors tie: the shared z is numbered between the
        // two sides, so the smallest id picks y on the left and z on the right.
        let mut a = Arena::new();
        let v: Vec<Id> = ["xl", "yl", "wl", "z", "xr", "yr", "wr"]
            .iter()
            .map(|n| a.new_var(n))
            .collect();
        let (l1, l2, l3) = (a.mul(v[0], v[3]), a.mul(v[1], v[3]), a.mul(v[2], v[1]));
        let (r1, r2, r3) = (a.mul(v[4], v[3]), a.mul(v[5], v[3]), a.mul(v[6], v[5]));
        let left = a.sum([l1, l2, l3]);
        let right = a.sum([r3, r1, r2]);
        let pairs = [[0, 4], [1, 5], [2, 6]];
        let paired = |a: &mut Arena, keys: &MirrorKeys| {
            let p = optimize_with(a, &[left, right], 7, &[0, 2], keys).expect("verified");
            let lanes = crate::lanes::pair(a, &p, &pairs);
            let (l, r) = (lanes.member.get(&p.roots[0]), lanes.member.get(&p.roots[1]));
            l.is_some() && l.map(|m| m.0) == r.map(|m| m.0)
        };
        let mut plain = a.clone();
        assert!(
            !paired(&mut plain, &MirrorKeys::new(7, &[])),
            "ids alone order them apart"
        );
        assert!(
            paired(&mut a, &MirrorKeys::new(7, &pairs)),
            "the keys order them alike"
        );
    }

    #[test]
    fn demand_order_emits_a_ready_chain_early_and_partners_together() {
        let mut a = Arena::new();
        let v: Vec<Id> = (0..8).map(|k| a.new_var(&format!("x{k}"))).collect();
        let s = a.mul(v[0], v[1]);
        let u = a.mul(s, v[2]);
        let r0 = a.mul(u, v[3]);
        let r1 = a.add(s, v[4]); // its only shared input, s, is ready once r0 is done
        let q = a.mul(v[5], v[6]);
        let r2 = a.mul(q, v[7]);
        let p = schedule(&a, &[r0, r1, r2]);
        let pos = |lets: &[Id], x: Id| lets.iter().position(|&y| y == x).expect("scheduled");
        // Keys visit r0, then r2, then r1.
        let lets = demand_order(&a, &p, &[0, 2, 1], &[]);
        assert!(pos(&lets, r1) < pos(&lets, q), "r1's chain before r2's");
        // A pair's partner follows its member.
        let lets = demand_order(&a, &p, &[0, 2, 1], &[[u, q]]);
        assert_eq!(pos(&lets, q), pos(&lets, u) + 1);
        let mut sorted = lets.clone();
        sorted.sort_unstable();
        let mut expected = p.lets.clone();
        expected.sort_unstable();
        assert_eq!(sorted, expected, "a permutation of the same lets");
    }

    #[test]
    fn pulls_numeric_coefficients_out() {
        let mut a = Arena::new();
        let x = a.new_var("x");
        let y = a.new_var("y");
        let t1 = a.scale(2.5, x);
        let t2 = a.scale(2.5, y);
        let s = a.add(t1, t2);
        let p = optimize(&mut a, &[s], 7).expect("verified");
        assert_eq!(p.counts.total(), 2, "2.5·(x + y)");
        let v = a.eval(&[0.3, -1.1]);
        assert!((v[p.roots[0] as usize] - 2.5 * (0.3 - 1.1)).abs() < 1e-15);
    }
}
