//! Emission of the mirrored pairs of [`crate::lanes`] as two-lane operations (`crate::F2`),
//! for unchunked functions; everything else is emitted as in [`super::function_body`].

use super::{
    FunctionSpec, Fusion, StorePlan, fma_fusion, fma_rhs, let_rhs, lookup, operands, output_arrays,
    output_declarations, prologue, prologue_with_trig,
};
use crate::expr::{Arena, Id, Node};
use crate::lanes::{Lanes, strip};
use crate::optimize::Program;
use crate::trace::{Traced, VarKind};
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
use std::collections::HashMap;

/// Mirrored coordinates up to which every choice of lane parities is tried (more are tried
/// one at a time).
pub const MAX_PARITY_SEARCH: usize = 8;

/// The body of an unchunked function whose mirrored pairs ([`crate::lanes`]) are computed as
/// two-lane operations (`crate::F2`); everything else is emitted as in [`super::function_body`].
///
/// A pair's vector holds its two nodes' values up to a sign per lane (`sigma`), so that a
/// mirror that differs by negations costs nothing: products multiply the signs, and a sum whose
/// operands' signs differ between the lanes becomes one multiply-add by a constant ±1 vector
/// (exact). A scalar reads a lane where it needs one (`to_array()[lane]`, negated by its sign).
struct LaneEmitter<'a> {
    arena: &'a Arena,
    p: &'a Program,
    lanes: &'a Lanes,
    prep: &'a Prepared,
    /// Names of the inputs, constants and emitted values.
    names: HashMap<Id, TokenStream>,
    /// Emitted pair vectors: name and per-lane sign.
    vecs: HashMap<usize, (Ident, [bool; 2])>,
    splats: HashMap<Id, Ident>,
    const_vecs: HashMap<(u64, u64), Ident>,
    stmts: Vec<TokenStream>,
    /// Leaf pairs packed with their right lane negated (chosen to avoid sign vectors).
    flips: &'a [bool],
    /// Sums whose operands' signs differ between the lanes (each costs a sign vector).
    mixed: usize,
}

impl LaneEmitter<'_> {
    fn const_value(&self, x: Id) -> Option<f64> {
        let (b, neg) = strip(self.arena, x);
        self.arena.as_const(b).map(|c| if neg { -c } else { c })
    }

    /// The scalar value of node `id`, emitting a lane read or a deferred negation if needed.
    fn scalar(&mut self, id: Id) -> Result<TokenStream, String> {
        if let Ok(n) = lookup(self.arena, &self.names, id) {
            return Ok(n);
        }
        if let Some(&(k, lane)) = self.lanes.member.get(&id) {
            let (w, sigma) = self.vecs.get(&k).cloned().ok_or_else(|| {
                format!("internal: lane {lane} of pair {k} read before it is computed")
            })?;
            let x = format_ident!("x{}", id);
            let l = Literal::usize_unsuffixed(lane);
            let neg = if sigma[lane] { quote!(-) } else { quote!() };
            self.stmts.push(quote! { let #x = #neg #w.to_array()[#l]; });
            self.names.insert(id, quote!(#x));
            return Ok(quote!(#x));
        }
        if let Node::Neg(y) = self.arena.node(id)
            && let Some(&n) = self.prep.pos.get(&id)
        {
            // A negation deferred because its operand lives in a lane.
            let y = self.scalar(y)?;
            let t = format_ident!("t{}", n);
            self.stmts.push(quote! { let #t = -#y; });
            self.names.insert(id, quote!(#t));
            return Ok(quote!(#t));
        }
        Err(format!("internal: node {id} used before definition"))
    }

    /// A scalar let (or a fused sum), its operands first.
    fn emit_scalar(&mut self, id: Id, n: usize) -> Result<(), String> {
        let mut reads = operands(self.arena, self.p, id);
        if let Some(f) = self.prep.fusion.get(&id) {
            reads = operands(self.arena, self.p, f.product);
            let addend = match self.arena.node(f.addend) {
                Node::Neg(z) if self.p.folded_neg[f.addend as usize] => z,
                _ => f.addend,
            };
            reads.push(addend);
        }
        for r in reads {
            self.scalar(r)?;
        }
        let (arena, names) = (self.arena, &self.names);
        let name = |x: Id| lookup(arena, names, x);
        let rhs = match self.prep.fusion.get(&id) {
            Some(f) => fma_rhs(arena, self.p, f, &name)?,
            None => let_rhs(arena, self.p, id, &name)?,
        };
        let t = format_ident!("t{}", n);
        self.stmts.push(quote! { let #t = #rhs; });
        self.names.insert(id, quote!(#t));
        Ok(())
    }

    /// The vector of one operand slot `[left, right]` of a pair, and its per-lane signs.
    /// `want`: the lane signs a constant vector should carry (constants take any signs, so a
    /// sum with a constant never needs a sign vector); other operands ignore it.
    fn operand_vec(
        &mut self,
        lo: Id,
        ro: Id,
        want: Option<[bool; 2]>,
    ) -> Result<(TokenStream, [bool; 2]), String> {
        if let (Some(a), Some(b)) = (self.const_value(lo), self.const_value(ro)) {
            // By default the sign difference of a mirror's constants (a y coordinate, say)
            // is carried as a lane sign, like the negations of the other operands.
            let want = want.unwrap_or([false, (a < 0.0) != (b < 0.0)]);
            let signed = |x: f64, flip: bool| if flip { -x } else { x };
            let key = (signed(a, want[0]).to_bits(), signed(b, want[1]).to_bits());
            if let Some(k) = self.const_vecs.get(&key) {
                return Ok((quote!(#k), want));
            }
            let k = format_ident!("kv{}", self.const_vecs.len());
            let lane = |x: Id, flip: bool| -> Result<TokenStream, String> {
                let (b, neg) = strip(self.arena, x);
                let name = lookup(self.arena, &self.names, b)?;
                Ok(if neg ^ flip { quote!(-#name) } else { name })
            };
            let (la, lb) = (lane(lo, want[0])?, lane(ro, want[1])?);
            self.stmts
                .push(quote! { let #k = crate::F2::new([#la, #lb]); });
            self.const_vecs.insert(key, k.clone());
            return Ok((quote!(#k), want));
        }
        let (lb, ln) = strip(self.arena, lo);
        let (rb, rn) = strip(self.arena, ro);
        if lb == rb {
            let s = match self.splats.get(&lb) {
                Some(s) => s.clone(),
                None => {
                    let x = self.scalar(lb)?;
                    let s = format_ident!("b{}", lb);
                    self.stmts.push(quote! { let #s = crate::F2::splat(#x); });
                    self.splats.insert(lb, s.clone());
                    s
                }
            };
            return Ok((quote!(#s), [ln, rn]));
        }
        match (self.lanes.member.get(&lb), self.lanes.member.get(&rb)) {
            (Some(&(k, 0)), Some(&(k2, 1))) if k == k2 => {
                if !self.lanes.operands.contains_key(&k) {
                    self.emit_pair(k, false)?; // a leaf pair: packed where first needed
                }
                let (w, s) = self
                    .vecs
                    .get(&k)
                    .cloned()
                    .ok_or_else(|| format!("internal: pair {k} used before it is computed"))?;
                Ok((quote!(#w), [s[0] ^ ln, s[1] ^ rn]))
            }
            _ => Err(format!(
                "internal: operands {lo}, {ro} of a pair do not mirror"
            )),
        }
    }

    /// Emits pair `k` unless it is already computed (or deferred into its sum, unless `force`).
    fn emit_pair(&mut self, k: usize, force: bool) -> Result<(), String> {
        if self.vecs.contains_key(&k) || (!force && self.prep.deferred.contains_key(&k)) {
            return Ok(());
        }
        let [l, r] = self.lanes.pairs[k];
        let w = format_ident!("w{}", k);
        let Some(&slots) = self.lanes.operands.get(&k) else {
            let (x, y) = (self.scalar(l)?, self.scalar(r)?);
            let flip = self.flips.get(k).copied().unwrap_or(false);
            let y = if flip { quote!(-#y) } else { y };
            self.stmts
                .push(quote! { let #w = crate::F2::new([#x, #y]); });
            self.vecs.insert(k, (w, [false, flip]));
            return Ok(());
        };
        let is_const = |e: &Self, s: [Id; 2]| e.const_value(s[0]).is_some();
        let (rhs, sigma) = if matches!(self.arena.node(l), Node::Mul(..)) {
            let (va, sa) = self.operand_vec(slots[0][0], slots[0][1], None)?;
            let (vb, sb) = self.operand_vec(slots[1][0], slots[1][1], None)?;
            (quote!(#va * #vb), [sa[0] ^ sb[0], sa[1] ^ sb[1]])
        } else {
            let folded = self.prep.folded.get(&k).copied();
            let mut fused = None;
            if let Some((q, slot)) = folded {
                // b = ±(q₁ q₂): one multiply-add when b enters with the same sign in both lanes.
                let [[q1, rq1], [q2, rq2]] = self.lanes.operands[&q];
                let (_, bn) = strip(self.arena, slots[slot][0]);
                let (_, rbn) = strip(self.arena, slots[slot][1]);
                let [a, ra] = slots[1 - slot];
                let (v1, v2, sq, va, sa);
                if is_const(self, [q2, rq2]) || is_const(self, [q1, rq1]) {
                    // A constant factor takes the signs that make the product enter like the
                    // addend in both lanes.
                    let ([c, rc], [x, rx]) = if is_const(self, [q2, rq2]) {
                        ([q2, rq2], [q1, rq1])
                    } else {
                        ([q1, rq1], [q2, rq2])
                    };
                    let (vx, sx) = self.operand_vec(x, rx, None)?;
                    (va, sa) = self.operand_vec(a, ra, None)?;
                    let want = [sa[0] ^ sx[0] ^ bn, sa[1] ^ sx[1] ^ rbn];
                    let (vc, sc) = self.operand_vec(c, rc, Some(want))?;
                    (v1, v2) = (vx, vc);
                    sq = [sx[0] ^ sc[0] ^ bn, sx[1] ^ sc[1] ^ rbn];
                } else {
                    let (w1, s1) = self.operand_vec(q1, rq1, None)?;
                    let (w2, s2) = self.operand_vec(q2, rq2, None)?;
                    (v1, v2) = (w1, w2);
                    sq = [s1[0] ^ s2[0] ^ bn, s1[1] ^ s2[1] ^ rbn];
                    (va, sa) = self.operand_vec(a, ra, Some(sq))?;
                }
                let d = [sa[0] ^ sq[0], sa[1] ^ sq[1]];
                if d[0] == d[1] {
                    let rhs = if d[0] {
                        quote!(#v1.mul_neg_add(#v2, #va))
                    } else {
                        quote!(#v1.mul_add(#v2, #va))
                    };
                    fused = Some((rhs, sa));
                } else {
                    self.emit_pair(q, true)?;
                }
            }
            match fused {
                Some(f) => f,
                None => {
                    // A constant takes the other operand's signs.
                    let (va, sa, vb, sb) = if is_const(self, slots[0]) {
                        let (vb, sb) = self.operand_vec(slots[1][0], slots[1][1], None)?;
                        let (va, sa) = self.operand_vec(slots[0][0], slots[0][1], Some(sb))?;
                        (va, sa, vb, sb)
                    } else {
                        let (va, sa) = self.operand_vec(slots[0][0], slots[0][1], None)?;
                        let (vb, sb) = self.operand_vec(slots[1][0], slots[1][1], Some(sa))?;
                        (va, sa, vb, sb)
                    };
                    let d = [sa[0] ^ sb[0], sa[1] ^ sb[1]];
                    let rhs = match d {
                        [false, false] => quote!(#va + #vb),
                        [true, true] => quote!(#va - #vb),
                        _ => {
                            self.mixed += 1;
                            let signs = if d[0] {
                                quote!([-1.0, 1.0])
                            } else {
                                quote!([1.0, -1.0])
                            };
                            quote!(#vb.mul_add(crate::F2::new(#signs), #va))
                        }
                    };
                    (rhs, sa)
                }
            }
        };
        self.stmts.push(quote! { let #w = #rhs; });
        self.vecs.insert(k, (w, sigma));
        Ok(())
    }
}

/// Uses of each base node (negations looked through) by the function's operations and roots.
fn base_uses(arena: &Arena, p: &Program) -> HashMap<Id, u32> {
    let mut uses: HashMap<Id, u32> = HashMap::new();
    for &id in &p.lets {
        if let Node::Add(a, b) | Node::Mul(a, b) = arena.node(id) {
            for o in [a, b] {
                *uses.entry(strip(arena, o).0).or_default() += 1;
            }
        }
    }
    for &r in &p.roots {
        *uses.entry(strip(arena, r).0).or_default() += 1;
    }
    uses
}

/// What [`lane_statements`] needs that does not depend on the leaf flips: computed once per
/// function, not once per choice of parities.
struct Prepared {
    plan: StorePlan,
    /// Names of the inputs and the constants.
    names: HashMap<Id, TokenStream>,
    /// Position of each let in `p.lets` (its `t` name).
    pos: HashMap<Id, usize>,
    /// Scalar multiply-adds (neither the sum nor the product in a pair), and their products.
    fusion: HashMap<Id, Fusion>,
    absorbed: std::collections::HashSet<Id>,
    /// Product pairs whose one use is slot `.1` of pair sum `.0`: emitted inside it as a
    /// multiply-add when the product enters with the same sign in both lanes.
    deferred: HashMap<usize, (usize, usize)>,
    /// The same by sum: its deferred product and that product's slot.
    folded: HashMap<usize, (usize, usize)>,
    /// The scheduled negation of each pair member that has one.
    negs: HashMap<Id, Id>,
}

impl Prepared {
    fn new(
        t: &Traced,
        spec: &FunctionSpec<'_>,
        consts: &HashMap<Id, Ident>,
        lanes: &Lanes,
    ) -> Self {
        let arena = &t.arena;
        let p = spec.program;
        let (_, mut names) = prologue(t, p);
        for (&id, k) in consts {
            names.insert(id, quote!(#k));
        }
        let mut fusion = fma_fusion(arena, p);
        fusion.retain(|sum, f| {
            !lanes.member.contains_key(sum) && !lanes.member.contains_key(&f.product)
        });
        let absorbed = fusion.values().map(|f| f.product).collect();
        let uses = base_uses(arena, p);
        let mut deferred: HashMap<usize, (usize, usize)> = HashMap::new();
        for (k, &[l, _]) in lanes.pairs.iter().enumerate() {
            if !matches!(arena.node(l), Node::Add(..)) {
                continue;
            }
            let Some(slots) = lanes.operands.get(&k) else {
                continue;
            };
            for (slot, &[lo, ro]) in slots.iter().enumerate() {
                let (lb, rb) = (strip(arena, lo).0, strip(arena, ro).0);
                if let Some(&(q, 0)) = lanes.member.get(&lb)
                    && lanes.pairs[q] == [lb, rb]
                    && matches!(arena.node(lb), Node::Mul(..))
                    && uses.get(&lb) == Some(&1)
                    && uses.get(&rb) == Some(&1)
                    && !deferred.contains_key(&q)
                {
                    deferred.insert(q, (k, slot));
                    break;
                }
            }
        }
        let folded = deferred
            .iter()
            .map(|(&q, &(k, slot))| (k, (q, slot)))
            .collect();
        let negs = p
            .lets
            .iter()
            .filter_map(|&id| match arena.node(id) {
                Node::Neg(y) if lanes.member.contains_key(&y) => Some((y, id)),
                _ => None,
            })
            .collect();
        Prepared {
            negs,
            plan: StorePlan::new(arena, p, spec.outputs, t.nv),
            names,
            pos: p.lets.iter().enumerate().map(|(n, &id)| (id, n)).collect(),
            fusion,
            absorbed,
            deferred,
            folded,
        }
    }
}

/// [`super::function_body`] with the pairs of `lanes` in two-lane vectors (see [`LaneEmitter`]).
///
/// Which leaf pairs to pack with a negated right lane follows the mirror's parities: each pair
/// of mirrored coordinates is either the same or the opposite angle on the two sides, which
/// flips the sine, the angle and the velocity together (never the cosine). The parities are
/// chosen to minimise the sums that need a sign vector: by trying every combination for up
/// to [`MAX_PARITY_SEARCH`] coordinates, one coordinate at a time beyond.
pub(super) fn lane_body(
    t: &Traced,
    spec: &FunctionSpec<'_>,
    consts: &HashMap<Id, Ident>,
    lanes: &Lanes,
) -> Result<TokenStream, String> {
    let offset = if t.floating { 6 } else { 0 };
    // The coordinate whose parity flips each leaf pair (none for cosines and other pairs).
    let group: Vec<Option<usize>> = lanes
        .pairs
        .iter()
        .enumerate()
        .map(|(k, &[l, _])| {
            if lanes.operands.contains_key(&k) {
                return None;
            }
            match t.arena.node(l) {
                Node::Var(v) | Node::Sin(v) => match t.vars.get(v as usize)? {
                    VarKind::Theta(c) => Some(*c),
                    VarKind::Vel(i) if *i >= offset => Some(i - offset),
                    _ => None,
                },
                _ => None,
            }
        })
        .collect();
    let mut coords: Vec<usize> = group.iter().flatten().copied().collect();
    coords.sort_unstable();
    coords.dedup();
    let flips_of = |bits: &[bool]| -> Vec<bool> {
        group
            .iter()
            .map(|g| {
                g.is_some_and(|c| coords.iter().position(|&x| x == c).is_some_and(|i| bits[i]))
            })
            .collect()
    };
    let prep = Prepared::new(t, spec, consts, lanes);
    let run = |bits: &[bool]| lane_statements(t, spec, lanes, &prep, &flips_of(bits));
    let mut bits = vec![false; coords.len()];
    let (mut stmts, mut best) = run(&bits)?;
    if coords.len() <= MAX_PARITY_SEARCH {
        for mask in 1u32..(1 << coords.len()) {
            if best == 0 {
                break;
            }
            let b: Vec<bool> = (0..coords.len()).map(|i| mask >> i & 1 == 1).collect();
            let (s, mixed) = run(&b)?;
            if mixed < best {
                (stmts, best) = (s, mixed);
            }
        }
    } else {
        for i in 0..coords.len() {
            bits[i] = true;
            let (s, mixed) = run(&bits)?;
            if mixed < best {
                (stmts, best) = (s, mixed);
            } else {
                bits[i] = false;
            }
        }
    }
    let (mut body, _) =
        prologue_with_trig(t, spec.program, &paired_trig_order(t, lanes, spec.program));
    body.extend(output_declarations(spec.outputs));
    body.extend(stmts);
    let ret = output_arrays(spec.outputs);
    Ok(quote! { #(#body)* #ret })
}

/// The angles of the function's `sin_cos_n` call with mirrored ones side by side (left, right),
/// so that each pair of sines or cosines is one half of a vector register as computed.
fn paired_trig_order(t: &Traced, lanes: &Lanes, p: &Program) -> Vec<u32> {
    let mut order: Vec<u32> = Vec::with_capacity(p.trig_vars.len());
    for &[l, r] in &lanes.pairs {
        if let (Node::Sin(a) | Node::Cos(a), Node::Sin(b) | Node::Cos(b)) =
            (t.arena.node(l), t.arena.node(r))
            && p.trig_vars.contains(&a)
            && p.trig_vars.contains(&b)
            && !order.contains(&a)
            && !order.contains(&b)
        {
            order.extend([a, b]);
        }
    }
    for &k in &p.trig_vars {
        if !order.contains(&k) {
            order.push(k);
        }
    }
    order
}

/// The statements of [`lane_body`] after the prologue and the output declarations, for one
/// choice of leaf flips, and the number of sums that needed a sign vector.
fn lane_statements(
    t: &Traced,
    spec: &FunctionSpec<'_>,
    lanes: &Lanes,
    prep: &Prepared,
    flips: &[bool],
) -> Result<(Vec<TokenStream>, usize), String> {
    let arena = &t.arena;
    let p = spec.program;
    let plan = &prep.plan;
    let mut e = LaneEmitter {
        arena,
        p,
        lanes,
        prep,
        names: prep.names.clone(),
        vecs: HashMap::new(),
        splats: HashMap::new(),
        const_vecs: HashMap::new(),
        stmts: Vec::new(),
        flips,
        mixed: 0,
    };
    let root_expr = |e: &mut LaneEmitter<'_>, r: Id| -> Result<TokenStream, String> {
        if let Node::Neg(y) = arena.node(r)
            && p.folded_neg[r as usize]
        {
            let y = e.scalar(y)?;
            return Ok(quote!(-#y));
        }
        e.scalar(r)
    };
    for &(k, r) in &plan.early {
        let x = root_expr(&mut e, r)?;
        e.stmts.push(plan.slots[k].store(&x));
    }
    // Stores anchored at a pair (its members, or their negations) are flushed as soon as the
    // pair is computed, for both lanes: otherwise a lane waits, live, until the program order
    // reaches its own node.
    let mut flushed = std::collections::HashSet::new();
    for (n, &id) in p.lets.iter().enumerate() {
        if flushed.contains(&id) {
            continue; // its pair is computed and its stores are made
        }
        if let Some(&(k, _)) = lanes.member.get(&id) {
            e.emit_pair(k, false)?;
            if e.vecs.contains_key(&k) {
                for &x in &lanes.pairs[k] {
                    for a in std::iter::once(x).chain(prep.negs.get(&x).copied()) {
                        if a != id && flushed.insert(a) {
                            for &(k, r) in plan.after(a) {
                                let x = root_expr(&mut e, r)?;
                                e.stmts.push(plan.slots[k].store(&x));
                            }
                        }
                    }
                }
            }
        } else if prep.absorbed.contains(&id) {
            continue; // emitted inside the sum that is its only use
        } else if let Node::Neg(y) = arena.node(id)
            && lanes.member.contains_key(&strip(arena, y).0)
            && plan.after(id).is_empty()
        {
            continue; // read through by the pairs; emitted where a scalar needs it
        } else {
            e.emit_scalar(id, n)?;
        }
        for &(k, r) in plan.after(id) {
            let x = root_expr(&mut e, r)?;
            e.stmts.push(plan.slots[k].store(&x));
        }
    }
    Ok((e.stmts, e.mixed))
}
